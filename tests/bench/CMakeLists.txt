# Benchmarks: built on request (not part of ctest). See docs/benchmarks.md.
