# The embedded default, built with the project: the project-authored humanoid
# library, normalised with the default model's W, B, and the controller for
# that pair. `avatard` with no arguments runs them (server/config.c), and the
# daemon's tests use them. Both take about a second to build.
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
  input : files('default/model.avm'),
  depends : default_library,
  command : [avatar_exe, 'controller', 'build', '-o', '@OUTPUT@', '--model', '@INPUT@',
             '--library', default_library_dir],
  build_by_default : true)
