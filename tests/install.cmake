# tests for install: being written
