# Benchmarks: run with `meson test -C build --benchmark --verbose`. They print
# figures (ratios against baselines measured in the same run); they never fail
# on speed.

bench_prosody = executable('bench_prosody', 'bench_prosody.c',
  include_directories : [test_inc, config_inc],
  dependencies : [libavatar_dep, opus_dep])
benchmark('prosody', bench_prosody, env : test_env, timeout : 600)
