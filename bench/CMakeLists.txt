# Benchmarks live here; speed claims come from these, never from tests.
