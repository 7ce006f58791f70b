# Benchmarks: run with `meson test -C build --benchmark --verbose`. They print
# figures (ratios against baselines measured in the same run); they never fail
# on speed.
