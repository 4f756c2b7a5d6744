# Benchmarks live in the relight driver (relight bench-lighting); see README.
