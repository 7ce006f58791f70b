# server/: the daemon (avatard) and, in cli/, the command-line tool (avatar).
#
# The daemon's code is one internal static library, libavd, that avatard
# (avatard.c is only its main), `avatar loadtest` (the socket seam, the
# open-file limit) and the tests link: each file is compiled once, and no
# test compiles a server/ file by path.
avd_sources = files(
  'admission.c',
  'cluster.c',
  'dispatch.c',
  'config.c',
  'event_lanes.c',
  'fd_limit.c',
  'http.c',
  'inputs.c',
  'installed.c',
  'keywords.c',
  'log.c',
  'metrics.c',
  'refusal.c',
  'reload.c',
  'resources.c',
  'room.c',
  'rtp_ingest.c',     # RTP ingest (issue 20): UDP, recvmmsg, the stream table
  'rtp_jitter.c',     #   a stream's reorder window and clock
  'rtp_packet.c',     #   RTP + Opus parsing
  'gateway.c',        #   gateway sessions' declared streams
  'send_queue.c',
  'server.c',
  'session.c',
  'spotter.c',
  'worker.c',
  'net' / 'poll_modify.c',
  'net' / 'socket_events.c',
  'net' / 'write_first.c',
)
avd_inc = include_directories('.', 'net')
avd_ext_deps = [libavatar_dep, avproto_dep, libuv_dep, lws_dep, opus_dep, sndfile_dep,
                jansson_dep, thread_dep, hiredis_dep, dependency('dl'), systemd_dep, m_dep]
libavd = static_library('avd', avd_sources,
  include_directories : [config_inc, avd_inc],
  dependencies : avd_ext_deps)
avd_dep = declare_dependency(link_with : libavd, include_directories : [config_inc, avd_inc],
  dependencies : avd_ext_deps)

# net/socket_events.c's uv_poll_start() must be the one libwebsockets'
# libuv plugin (a shared object) binds to: exported from the executable.
poll_modify_link_args = ['-Wl,--export-dynamic-symbol=uv_poll_start']

avatard_exe = executable('avatard', 'avatard.c',
  install : true,
  link_args : poll_modify_link_args,
  dependencies : [avd_dep])

subdir('cli')
# Declared here, not in cli/, so that both programs are in build/server/.
avatar_exe = executable('avatar', 'cli' / 'avatar.c',
  install : true,
  link_args : poll_modify_link_args,
  dependencies : [avatar_cli_dep])
