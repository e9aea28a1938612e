# tests for descriptor
