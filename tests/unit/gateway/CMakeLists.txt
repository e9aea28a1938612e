# tests for gateway
