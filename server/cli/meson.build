# server/cli/: the `avatar` tool. Its commands are a static library (the
# tests link its command table: tests/unit/test_cli_commands.c); avatar.c
# is only main(). It links the daemon's library for `avatar loadtest` alone.
avatar_cli_sources = files(
  'cli.c',
  'commands.c',
  'cmd_library.c',
  'cmd_controller.c',
  'cmd_synth.c',
  'cmd_eval.c',
  'cmd_token.c',
  'cmd_prosody.c',
  'cmd_render.c',
  'cmd_model.c',
  'cmd_loadtest.c',
  'loadtest_rtp.c',   # loadtest --rtp: RTP with sendmmsg (issue 20)
  'cmd_keywords.c',
)
libavatar_cli = static_library('avatar_cli', avatar_cli_sources,
  dependencies : [avd_dep])
avatar_cli_dep = declare_dependency(link_with : libavatar_cli,
  include_directories : include_directories('.'), dependencies : [avd_dep])

