# lib/: the method as a library (motion, prosody, inference, control).
# Pure computation and file formats: no sockets, no threads of its own.
lib_sources = files(
  'av_error.c',
  'av_fileio.c',
  'av_binfile.c',
  'av_bvh.c',
  'av_fk.c',
  'av_trajectory.c',
  'av_kinematics.c',
  'av_segment.c',
  'av_library.c',
  'av_resample.c',
  'av_audio_file.c',
  'av_pitch.c',
  'av_prosody.c',
  'av_textgrid.c',
  'av_opus.c',
)

lib_deps = [m_dep, jansson_dep, opus_dep, sndfile_dep]

libavatar = static_library('avatar', lib_sources,
  include_directories : config_inc,
  dependencies : lib_deps)

libavatar_dep = declare_dependency(
  link_with : libavatar,
  include_directories : include_directories('.'),
  dependencies : lib_deps)
