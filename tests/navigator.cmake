# tests for navigator
