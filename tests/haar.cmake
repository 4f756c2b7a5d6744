# tests for haar: being written
