# server/: the daemon (avatard) and the command-line tool (avatar).
avatar_cli_sources = files(
  'avatar.c',
  'cli.c',
  'cmd_library.c',
  'cmd_controller.c',
  'cmd_synth.c',
  'cmd_token.c',
  'cmd_prosody.c',
  'cmd_render.c',
  'cmd_model.c',
  'cmd_loadtest.c',
  'cmd_keywords.c',
  'fd_limit.c',
)

avatar_exe = executable('avatar', avatar_cli_sources,
  include_directories : config_inc,
  dependencies : [libavatar_dep, avproto_dep, libuv_dep, lws_dep, jansson_dep, m_dep])

avatard_sources = files(
  'avatard.c',
  'cluster.c',
  'config.c',
  'event_lanes.c',
  'fd_limit.c',
  'http.c',
  'inputs.c',
  'keywords.c',
  'log.c',
  'metrics.c',
  'reload.c',
  'resources.c',
  'room.c',
  'server.c',
  'session.c',
  'worker.c',
)

avatard_exe = executable('avatard', avatard_sources,
  include_directories : config_inc,
  dependencies : [libavatar_dep, avproto_dep, libuv_dep, lws_dep, opus_dep, sndfile_dep,
                  jansson_dep, thread_dep, hiredis_dep])
