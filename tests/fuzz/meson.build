# libFuzzer harnesses (configure with CC=clang -Dfuzz=true, see README.md here).
fuzz_harnesses = {
  'proto_frames' : [[], [avproto_dep]],
  'proto_json' : [[], [avproto_dep]],
  'bvh' : [[], []],
  'npy' : [[], []],
  'files' : [[], []],
  'textgrid' : [[], []],
  'rttm' : [[], []],
  'prosody_opus' : [[], []],
  'rtp' : [[], [avd_dep]],
  'config' : [[], [avd_dep]],
}
fuzz_exes = []
foreach name, spec : fuzz_harnesses
  fuzz_exes += executable('fuzz_' + name, ['fuzz_' + name + '.c'] + spec[0],
    include_directories : [test_inc, config_inc],
    dependencies : [libavatar_dep] + spec[1],
    link_args : ['-fsanitize=fuzzer'])
endforeach

run_target('fuzz',
  command : [find_program('run.sh'), meson.current_build_dir(), '60'],
  depends : fuzz_exes)
