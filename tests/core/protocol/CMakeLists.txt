# tests for core/protocol
