# tests for select: being written
