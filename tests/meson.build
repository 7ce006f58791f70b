# tests/: the suites.
#   unit         lib/ and proto/ in isolation (also run under ASan+UBSan in CI)
#   integration  the real daemon and tools on loopback
#   browser      the web client in real Chromium
# Tests that need ../shared/data skip (exit 77) without it, and fail under CI=true.
test_env = environment()
test_env.set('AVATAR_SHARED_DATA', shared_data)
test_env.set('AVATAR_TEST_TMP', meson.current_build_dir() / 'tmp')
test_env.set('AVATAR_BIN', meson.project_build_root() / 'server')
test_inc = include_directories('.')

# One file per feature; each is its own executable in the 'unit' suite.
unit_tests = {
  'bvh' : [],
  'fk' : [],
  'segment' : [],
  'kinematics' : [],
  'control' : [],
  'controller' : [],
  'library' : [],
  'motion_realdata' : [],
  'curve' : [],
  'gen_humanoid' : [jansson_dep],
  'gen_tentacles' : [jansson_dep],
  'render' : [],
  'gen_realdata' : [],
}

foreach name, extra_deps : unit_tests
  exe = executable('test_' + name, 'unit' / 'test_' + name + '.c',
    include_directories : [test_inc, config_inc],
    dependencies : [libavatar_dep] + extra_deps)
  test(name, exe, suite : 'unit', env : test_env, timeout : 300)
endforeach


# Integration: the built binaries, run as a user would.
integration_tests = {
  'cli_library' : [jansson_dep, m_dep],
  'cli_generate' : [jansson_dep],
}
foreach name, extra_deps : integration_tests
  exe = executable('test_' + name, 'integration' / 'test_' + name + '.c',
    include_directories : [test_inc, config_inc],
    dependencies : extra_deps)
  test(name, exe, suite : 'integration', env : test_env, timeout : 300,
    depends : [avatar_exe, avatard_exe])
endforeach

subdir('bench')
