# avatar: a networked avatar server that gives avatars body language from
# their owners' live voices (Levine et al., "Gesture Controllers", 2010).
#
# Layout: lib/ is the method as a library (pure computation and file formats),
# proto/ the wire protocol, server/ the daemon and the command-line tool,
# client-web/ the browser client, tests/ the suites, configs/ the configs.
project('avatar', 'c',
  version : '0.1.0',
  license : 'MIT',
  meson_version : '>= 1.0.0',
  default_options : [
    'c_std=gnu11',
    'warning_level=2',     # -Wall -Wextra
    'werror=true',
    'buildtype=debugoptimized',
    'b_ndebug=if-release',
  ])

cc = meson.get_compiler('c')
add_project_arguments('-D_GNU_SOURCE', language : 'c')
if get_option('fuzz')
  # Coverage for libFuzzer in everything; the harnesses link the fuzzer itself.
  add_project_arguments('-fsanitize=fuzzer-no-link',
    '-fsanitize-coverage-ignorelist=' + meson.project_source_root() / 'tests' / 'fuzz' / 'coverage-ignore.txt',
    language : 'c')
endif

m_dep       = cc.find_library('m')
thread_dep  = dependency('threads')
libuv_dep   = dependency('libuv')
opus_dep    = dependency('opus')
lws_dep     = dependency('libwebsockets')
jansson_dep = dependency('jansson')
sndfile_dep = dependency('sndfile')
systemd_dep = dependency('libsystemd') # sd_notify readiness for the service; libsystemd-dev
hiredis_dep = dependency('hiredis')  # cluster mode (server/cluster.h); Debian: libhiredis-dev
# Keyword spotting (issue 10): PocketSphinx, optional (meson_options.txt 'keywords').
pocketsphinx_dep = dependency('pocketsphinx', required : get_option('keywords'))

# Installed layout (`meson install`, any --prefix, DESTDIR respected): bin/avatard
# and bin/avatar; DATADIR/avatar/ the web client, the default library, controller,
# model and tones; SYSCONFDIR/avatar/avatard.json the reference config with paths
# relative to itself into DATADIR/avatar (so a DESTDIR tree runs as installed);
# the systemd unit. The installed avatard finds that config from its own place.
fs = import('fs')
prefix = get_option('prefix')
avatar_datadir = get_option('datadir') / 'avatar'
avatar_confdir = get_option('sysconfdir') / 'avatar'
relpath = ['-c', 'import os, sys; print(os.path.relpath(sys.argv[1], sys.argv[2]))']
python_prog = find_program('python3')
conf_to_data = run_command(python_prog, relpath, prefix / avatar_datadir, prefix / avatar_confdir,
                           check : true).stdout().strip()
bin_to_conf = run_command(python_prog, relpath, prefix / avatar_confdir / 'avatard.json',
                          prefix / get_option('bindir'), check : true).stdout().strip()

# Where the real data lives (never committed, see ../shared/data/README.md).
shared_data = get_option('shared_data')
if shared_data == ''
  shared_data = meson.project_source_root() / '..' / 'shared' / 'data'
endif

conf = configuration_data()
conf.set_quoted('AV_VERSION', meson.project_version())
conf.set_quoted('AV_SOURCE_ROOT', meson.project_source_root())
conf.set_quoted('AV_BUILD_ROOT', meson.project_build_root())
conf.set_quoted('AV_INSTALLED_CONFIG', prefix / avatar_confdir / 'avatard.json')
conf.set_quoted('AV_INSTALLED_CONFIG_FROM_BIN', bin_to_conf)
if pocketsphinx_dep.found()
  ps_modeldir = pocketsphinx_dep.get_variable(pkgconfig : 'modeldir',
                                              default_value : '/usr/share/pocketsphinx/model')
  conf.set('AV_HAVE_KEYWORDS', 1)
  conf.set_quoted('AV_KEYWORDS_MODEL_DIR', ps_modeldir / 'en-us' / 'en-us')
  conf.set_quoted('AV_KEYWORDS_DICT', ps_modeldir / 'en-us' / 'cmudict-en-us.dict')
endif
configure_file(output : 'av_config.h', configuration : conf)
config_inc = include_directories('.')

subdir('lib')
subdir('proto')
subdir('server')
subdir('configs')
subdir('client-web')
subdir('tests')
