# tests for real: being written
