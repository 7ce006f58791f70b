# The embedded default, built with the project: the project-authored humanoid
# library, normalised with the default model's W, B, and the controller for
# that pair. `avatard` with no arguments runs them (server/config.c), and the
# daemon's tests use them. The controller carries every semantic gesture of
# the library and the tones of default/tones.json (fitted from the
# Bandai-Namco styles and committed, so the build needs no data; see
# default/PROVENANCE.md). The library takes about a second, the controller a
# few (one value table per tone).
default_model = meson.current_source_dir() / 'default' / 'model.avm'
default_library_dir = meson.current_build_dir() / 'default-library'

default_library = custom_target('default_library',
  output : 'default-library.stamp',
  input : files('default/model.avm'),
  command : [find_program('sh'), '-c',
             '"$0" library generate --preset humanoid --normalise-from "$1" -o "$2" >/dev/null && touch "$3"',
             avatar_exe, '@INPUT@', default_library_dir, '@OUTPUT@'],
  build_by_default : true)

default_controller = custom_target('default_controller',
  output : 'default-controller.avc',
  input : files('default/model.avm', 'default/tones.json'),
  depends : default_library,
  command : [avatar_exe, 'controller', 'build', '-o', '@OUTPUT@', '--model', '@INPUT0@',
             '--library', default_library_dir, '--gestures', 'all', '--tones', '@INPUT1@'],
  build_by_default : true,
  install : true, install_dir : avatar_datadir)

# The reference config (avatard.json.in: every key, documented in README.md)
# with its paths filled in for this checkout: build/configs/avatard.json runs
# from any build directory (tests/integration/test_daemon_http.c starts it).
configure_file(input : 'avatard.json.in', output : 'avatard.json',
  configuration : {
    'WEB_ROOT' : meson.project_source_root() / 'client-web',
    'DEFAULT_CONTROLLER' : default_controller.full_path(),
    'DEFAULT_MODEL' : default_model,
  })

# Installed: the embedded default in DATADIR/avatar (the controller finds the
# library beside it: it records the path relative to itself), the reference
# config in SYSCONFDIR/avatar with paths relative to itself, and the systemd
# unit (avatard.service.in; `systemd-analyze verify` in tests/install).
install_data('default/model.avm', 'default/tones.json', 'default/PROVENANCE.md',
  install_dir : avatar_datadir)
install_subdir(default_library_dir, install_dir : avatar_datadir, exclude_directories : ['src'])
installed_config = configure_file(input : 'avatard.json.in', output : 'avatard.installed.json',
  configuration : {
    'WEB_ROOT' : conf_to_data / 'client-web',
    'DEFAULT_CONTROLLER' : conf_to_data / 'default-controller.avc',
    'DEFAULT_MODEL' : conf_to_data / 'model.avm',
  })
install_data(installed_config, rename : 'avatard.json',
  install_dir : avatar_confdir)

unitdir = get_option('systemdunitdir')
if unitdir == ''
  unitdir = get_option('prefix') / 'lib' / 'systemd' / 'system'
endif
configure_file(input : 'avatard.service.in', output : 'avatard.service',
  configuration : {
    'BINDIR' : prefix / get_option('bindir'),
    'CONFIG' : prefix / avatar_confdir / 'avatard.json',
  },
  install : true, install_dir : unitdir)
