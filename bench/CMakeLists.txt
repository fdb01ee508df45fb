# Benchmarks are programs, not tests; `ferroclimb bench ...` runs the ones the issues name.
