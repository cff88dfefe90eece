# tests for signal
