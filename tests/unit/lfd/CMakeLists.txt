# tests for lfd
