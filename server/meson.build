# server/: the daemon (avatard) and the command-line tool (avatar).
avatar_cli_sources = files(
  'avatar.c',
  'cli.c',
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
  'fd_limit.c',
  'poll_modify.c',
  'write_first.c',
)

# poll_modify.c's uv_poll_start() must be the one libwebsockets' libuv
# plugin (a shared object) binds to: exported from the executable.
poll_modify_link_args = ['-Wl,--export-dynamic-symbol=uv_poll_start']
dl_dep = dependency('dl')

avatar_exe = executable('avatar', avatar_cli_sources,
  include_directories : config_inc,
  install : true,
  link_args : poll_modify_link_args,
  dependencies : [libavatar_dep, avproto_dep, libuv_dep, lws_dep, jansson_dep, m_dep, dl_dep])

avatard_sources = files(
  'admission.c',
  'avatard.c',
  'cluster.c',
  'config.c',
  'event_lanes.c',
  'fd_limit.c',
  'http.c',
  'inputs.c',
  'installed.c',
  'keywords.c',
  'log.c',
  'metrics.c',
  'poll_modify.c',
  'reload.c',
  'resources.c',
  'room.c',
  'rtp_ingest.c',     # RTP ingest (issue 20): UDP, recvmmsg, the stream table
  'rtp_jitter.c',     #   a stream's reorder window and clock
  'rtp_packet.c',     #   RTP + Opus parsing
  'gateway.c',        #   gateway sessions' declared streams
  'server.c',
  'session.c',
  'spotter.c',
  'worker.c',
  'write_first.c',
)

avatard_exe = executable('avatard', avatard_sources,
  include_directories : config_inc,
  install : true,
  link_args : poll_modify_link_args,
  dependencies : [libavatar_dep, avproto_dep, libuv_dep, lws_dep, opus_dep, sndfile_dep,
                  jansson_dep, thread_dep, hiredis_dep, dl_dep, systemd_dep])
