# Benchmarks: run with `meson test -C build --benchmark --verbose`. They print
# figures (ratios against baselines measured in the same run); they never fail
# on speed. name : [program, extra dependencies, timeout (s), targets it runs]
benchmarks = {
  'library_build' : ['bench_library', [], 600, []],
  'inference' : ['bench_inference', [], 600, []],
  'controller_build' : ['bench_controller', [], 1200, []],
  'prosody' : ['bench_prosody', [opus_dep], 600, []],
  'quality' : ['bench_quality', [], 600, []],
  'semantic' : ['bench_semantic', [], 600, [default_controller]],
  'daemon' : ['bench_daemon', [avproto_dep, lws_dep, opus_dep], 600,
              [avatard_exe, default_controller]],
  'keywords' : ['bench_keywords', [opus_dep], 600, []],
  'capacity' : ['bench_capacity', [jansson_dep, opus_dep, avd_dep], 900,
                [avatar_exe, avatard_exe, default_controller]],
}
foreach name, spec : benchmarks
  exe = executable(spec[0], spec[0] + '.c',
    include_directories : [test_inc, config_inc],
    dependencies : [libavatar_dep] + spec[1])
  benchmark(name, exe, env : test_env, timeout : spec[2], depends : spec[3])
endforeach
