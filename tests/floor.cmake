# tests for floor
