# tests/: the suites.
#   unit         lib/ and proto/ in isolation (also run under ASan+UBSan in CI)
#   integration  the real daemon and tools on loopback
#   browser      the web client in real Chromium
# Tests that need ../shared/data skip (exit 77) without it, and fail under CI=true.
# Real speech every clone has (pocketsphinx-testdata's LibriVox clips, joined;
# tests/speech_fixture.h). Always remade: it is a copy, and it must notice the
# package being installed after the build was configured.
speech = custom_target('speech',
  output : ['librivox.wav', 'librivox.rttm'],
  input : files('speech' / 'make_speech.py'),
  command : [find_program('python3'), '@INPUT@', '@OUTPUT0@', '@OUTPUT1@'],
  build_always_stale : true,
  build_by_default : false)

test_env = environment()
test_env.set('AVATAR_SPEECH_WAV', speech[0].full_path())
test_env.set('AVATAR_SPEECH_RTTM', speech[1].full_path())
test_env.set('AVATAR_SHARED_DATA', shared_data)
test_env.set('AVATAR_TEST_TMP', meson.current_build_dir() / 'tmp')
test_env.set('AVATAR_BUILD_ROOT', meson.project_build_root())
test_env.set('AVATAR_BIN', meson.project_build_root() / 'server')
test_env.set('AVATAR_FIXTURE_MODEL', default_model)
test_env.set('AVATAR_FIXTURE_CONTROLLER', default_controller.full_path())
test_env.set('AVATAR_SOURCE_ROOT', meson.project_source_root())
test_env.set('AVATAR_PROTO_VECTORS', meson.project_source_root() / 'proto' / 'vectors' / 'vectors.json')
test_inc = include_directories('.')

# One file per feature; each is its own executable in the 'unit' suite.
unit_tests = {
  'harness' : [],
  'bvh' : [],
  'npy' : [],
  'coupling' : [],
  'fk' : [],
  'segment' : [],
  'kinematics' : [],
  'control' : [],
  'controller' : [],
  'motion_stats' : [],
  'synth' : [],
  'library' : [],
  'motion_realdata' : [],
  'hmm' : [],
  'gmm' : [],
  'lbfgs' : [],
  'crf' : [],
  'timegrid' : [],
  'model' : [],
  'inference_realdata' : [],
  'proto' : [avproto_dep, opus_dep],
  'pitch' : [],
  'prosody' : [opus_dep],
  'audio_file' : [sndfile_dep],
  'textgrid' : [],
  'prosody_realdata' : [],
  'prosody_speech' : [opus_dep],
  'curve' : [],
  'gen_humanoid' : [jansson_dep],
  'gen_tentacles' : [jansson_dep],
  'render' : [],
  'rttm' : [],
  'keywords' : [],
  # these need the build's default controller, model and library:
  'default_controller' : [], # the embedded default fits together
  'formats' : [],            # every binary format read and written back is the same bytes
  'gesture_switch' : [],
  'gesture_due' : [],
  'gesture_listens' : [],
  'loop_guard' : [],
}

foreach name, extra_deps : unit_tests
  exe = executable('test_' + name, 'unit' / 'test_' + name + '.c',
    include_directories : [test_inc, config_inc],
    dependencies : [libavatar_dep] + extra_deps)
  # the held-out folds train and animate two models: minutes under ASan
  test(name, exe, suite : 'unit', env : test_env,
    timeout : name == 'inference_realdata' ? 1200 : 300,
    depends : [speech, default_controller])
endforeach

# A server part that is pure computation: the queue behind a room's flush lanes.
test('event_lanes', executable('test_event_lanes', 'unit' / 'test_event_lanes.c',
    include_directories : [test_inc], dependencies : [avd_dep]),
  suite : 'unit', env : test_env)
# RTP ingest's pure parts (issue 20): the RTP + Opus parser, the reorder window.
test('rtp', executable('test_rtp', 'unit' / 'test_rtp.c',
    include_directories : [test_inc], dependencies : [avd_dep]),
  suite : 'unit', env : test_env)
# Daemon parts without a daemon: a client's send queue, a room's broadcast.
foreach name : ['send_queue', 'room']
  test(name, executable('test_' + name, 'unit' / 'test_' + name + '.c',
      include_directories : [test_inc], dependencies : [avd_dep]),
    suite : 'unit', env : test_env)
endforeach
# The daemon's include graph has no cycle (one module: a .c and its .h).
test('include_graph', python_prog,
  args : [files('unit' / 'test_include_graph.py'), meson.project_source_root() / 'server'],
  suite : 'unit')
# server/config.c's table of keys against configs/README.md and its parser.
test('config_keys', executable('test_config_keys', 'unit' / 'test_config_keys.c',
    include_directories : [test_inc], dependencies : [avd_dep, jansson_dep]),
  suite : 'unit', env : test_env)
# server/'s poll_modify and write_first on real sockets, each also with
# itself turned off (every request then goes to epoll as libuv would).
foreach name, off_var : {'poll_modify' : 'AVATAR_POLL_MODIFY', 'write_first' : 'AVATAR_WRITE_FIRST'}
  exe = executable('test_' + name, 'unit' / 'test_' + name + '.c',
    include_directories : [test_inc], dependencies : [avd_dep])
  test(name, exe, suite : 'unit', env : test_env)
  test(name + '_off', exe, suite : 'unit', env : environment({off_var : '0'}))
endforeach
# The tool's command tree: every group's --help lists every sub-command it runs.
test('cli_commands', executable('test_cli_commands', 'unit' / 'test_cli_commands.c',
    include_directories : [test_inc], dependencies : [avatar_cli_dep]),
  suite : 'unit', env : test_env, depends : [avatar_exe])
test('semantic', executable('test_semantic',
    'unit' / 'test_semantic.c',
    include_directories : [test_inc, config_inc], dependencies : [libavatar_dep]),
  suite : 'unit', env : test_env, depends : [default_controller], timeout : 120)


# Integration: the built binaries, run as a user would.
# Every one links the same set: daemon_fixture.h (config builder, hello,
# speech) needs libavatar, the codec, libwebsockets and Opus.
integration_deps = [libavatar_dep, avproto_dep, lws_dep, opus_dep, sndfile_dep, jansson_dep, m_dep]
integration_tests = [
  'cli_library',
  'cli_model',
  'model_realdata',
  'daemon_http',
  'daemon_ws',
  'daemon_reload',
  'daemon_auth',
  'daemon_limits',
  'daemon_control_frames',
  'daemon_idle',
  'daemon_tls',
  'atomic_writes',
  'cli_generate',
  'loadtest',
  'loadtest_refused',
  'daemon_admission',
  'daemon_gauges',
  'daemon_clock_step',
  'daemon_conformance',
  'cluster',
  'daemon_keywords',
  'daemon_inputs',
  'cli_keywords',
  'rtp_ingest',
]
# An LD_PRELOAD library that steps a process's wall clock (test_daemon_clock_step).
clock_step_lib = shared_module('clock_step', 'integration' / 'clock_step.c', name_prefix : '')
test_env.set('AVATAR_CLOCK_STEP_LIB', clock_step_lib.full_path())
foreach name : integration_tests
  exe = executable('test_' + name, 'integration' / 'test_' + name + '.c',
    include_directories : [test_inc, config_inc],
    dependencies : integration_deps)
  # One at a time: they time real daemons, and a neighbour's CPU burst would
  # make their timing checks flaky on a 2-core machine.
  test(name, exe, suite : 'integration', env : test_env, timeout : 300,
    is_parallel : false,
    depends : [avatar_exe, avatard_exe, default_controller, speech, clock_step_lib])
endforeach
# `meson install` into a DESTDIR and the installed daemon run from there
# (tests/install/test_install.py; systemd-analyze verify of the unit).
test('install', python_prog, args : [files('install' / 'test_install.py')],
  suite : 'integration', env : test_env, timeout : 300, is_parallel : false,
  depends : [avatar_exe, avatard_exe, default_controller])

# The protocol's test vectors are current (regenerated by their generator),
# and the JS twin passes them too (node's built-in test runner).
python3 = import('python').find_installation()
test('proto_vectors_current', python3,
  args : [proto_vector_gen, '--check', proto_vectors],
  suite : 'unit')
# The JSON Schema beside PROTOCOL.md agrees with the vectors and with the
# manifest the build serves (python3-jsonschema).
test('schema', python3,
  args : [files('unit' / 'test_schema.py'),
          meson.project_source_root() / 'proto' / 'schema' / 'avatar.v1.schema.json',
          proto_vectors, default_library_dir / 'manifest.json'],
  suite : 'unit', depends : [default_library])
node = find_program('node', required : false)
if node.found()
  test('proto_js', node,
    args : ['--test', files('js' / 'test_proto.mjs')],
    suite : 'unit', timeout : 120)
  test('coupling_js', node,
    args : ['--test', files('js' / 'test_coupling.mjs')],
    suite : 'unit', timeout : 60)
endif

# Browser: the web client (client-web/) in Debian's chromium, driven by
# playwright-core, against the real daemon; a headless C speaker gives the
# page an avatar that talks. The npm packages come from `npm ci` in
# tests/browser and client-web (setup.sh); each test skips (77) without them
# or without chromium, and fails so under CI=true.
browser_speaker = executable('browser_speaker', 'browser' / 'speaker.c',
  include_directories : [test_inc, config_inc, include_directories('integration')],
  dependencies : [libavatar_dep, avproto_dep, lws_dep, opus_dep])
if node.found()
  foreach name : ['view', 'microphone', 'hear']
    test('browser_' + name, node, args : [files('browser' / 'test_' + name + '.mjs')],
      suite : 'browser', env : test_env, timeout : 180, is_parallel : false,
      depends : [avatard_exe, default_controller, browser_speaker, speech])
  endforeach
endif

subdir('bench')
if get_option('fuzz')
  subdir('fuzz')
endif
