# tests for pdr
