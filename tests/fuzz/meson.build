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
  'rtp' : [[meson.project_source_root() / 'server' / 'rtp_packet.c',
            meson.project_source_root() / 'server' / 'rtp_jitter.c'], [opus_dep]],
  'config' : [[meson.project_source_root() / 'server' / 'config.c',
               meson.project_source_root() / 'server' / 'log.c'], [avproto_dep]],
}
fuzz_exes = []
foreach name, spec : fuzz_harnesses
  fuzz_exes += executable('fuzz_' + name, ['fuzz_' + name + '.c'] + spec[0],
    include_directories : [test_inc, config_inc, include_directories('../../server')],
    dependencies : [libavatar_dep] + spec[1],
    link_args : ['-fsanitize=fuzzer'])
endforeach

run_target('fuzz',
  command : [find_program('run.sh'), meson.current_build_dir(), '60'],
  depends : fuzz_exes)
