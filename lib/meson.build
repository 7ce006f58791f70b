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
  'av_hash.c',
  'av_delta.c',
  'av_successor.c',
  'av_parallel.c',
  'av_mdp.c',
  'av_dpsynth.c',
  'av_controller.c',
  'av_rng.c',
  'av_curve.c',
  'av_humanoid.c',
  'av_gen.c',
  'av_gen_humanoid.c',
  'av_gen_tentacles.c',
  'av_libcompare.c',
  'av_png.c',
  'av_render.c',
)

libcrypto_dep = dependency('libcrypto')
lib_deps = [m_dep, jansson_dep, thread_dep, libcrypto_dep]

libavatar = static_library('avatar', lib_sources,
  include_directories : config_inc,
  dependencies : lib_deps)

libavatar_dep = declare_dependency(
  link_with : libavatar,
  include_directories : include_directories('.'),
  dependencies : lib_deps)
