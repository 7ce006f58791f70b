# Benchmarks: run with `meson test -C build --benchmark --verbose`. They print
# figures (ratios against baselines measured in the same run); they never fail
# on speed.
bench_library = executable('bench_library', 'bench_library.c',
  include_directories : [test_inc, config_inc],
  dependencies : [libavatar_dep])
benchmark('library_build', bench_library, env : test_env, timeout : 600)
bench_inference = executable('bench_inference', 'bench_inference.c',
  include_directories : [test_inc, config_inc],
  dependencies : [libavatar_dep])
benchmark('inference', bench_inference, env : test_env, timeout : 600)

bench_controller = executable('bench_controller', 'bench_controller.c',
  include_directories : [test_inc, config_inc],
  dependencies : [libavatar_dep])
benchmark('controller_build', bench_controller, env : test_env, timeout : 1200)

bench_prosody = executable('bench_prosody', 'bench_prosody.c',
  include_directories : [test_inc, config_inc],
  dependencies : [libavatar_dep, opus_dep])
benchmark('prosody', bench_prosody, env : test_env, timeout : 600)

bench_quality = executable('bench_quality', 'bench_quality.c',
  include_directories : [test_inc, config_inc],
  dependencies : [libavatar_dep])
benchmark('quality', bench_quality, env : test_env, timeout : 600)

bench_daemon = executable('bench_daemon', 'bench_daemon.c',
  include_directories : [test_inc, config_inc],
  dependencies : [libavatar_dep, avproto_dep, lws_dep, opus_dep])
benchmark('daemon', bench_daemon, env : test_env, timeout : 600,
  depends : [avatard_exe, default_controller])

bench_capacity = executable('bench_capacity', 'bench_capacity.c',
  include_directories : [test_inc, config_inc],
  dependencies : [libavatar_dep, jansson_dep, opus_dep])
benchmark('capacity', bench_capacity, env : test_env, timeout : 900,
  depends : [avatar_exe, avatard_exe, default_controller])
