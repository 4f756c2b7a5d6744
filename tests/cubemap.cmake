# tests for cubemap: being written
