# tests for filter
