# tests for calib
