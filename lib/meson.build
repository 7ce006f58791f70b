# lib/: the method as a library (motion, prosody, inference, control).
# Pure computation and file formats: no sockets, no threads of its own.
lib_sources = files(
  'av_error.c',
  'av_fileio.c',
  'av_binfile.c',
  'av_bvh.c',
  'av_npy.c',
  'av_zeggs.c',
  'av_motion_file.c',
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
  'av_semantic.c',
  'av_style.c',
  'av_linalg.c',
  'av_kmeans.c',
  'av_chain.c',
  'av_hmm.c',
  'av_gmm.c',
  'av_lbfgs.c',
  'av_crf.c',
  'av_remap.c',
  'av_timegrid.c',
  'av_model.c',
  'av_train.c',
  'av_motion_stats.c',
  'av_coupling.c',
  'av_variety.c',
  'av_gesture.c',
  'av_loop_guard.c',
  'av_synth.c',
  'av_resample.c',
  'av_audio_file.c',
  'av_pitch.c',
  'av_prosody.c',
  'av_textgrid.c',
  'av_opus.c',
  'av_curve.c',
  'av_humanoid.c',
  'av_gen.c',
  'av_gen_humanoid.c',
  'av_gen_tentacles.c',
  'av_libcompare.c',
  'av_render.c',
  'av_corpus.c',
  'av_rttm.c',
)

libcrypto_dep = dependency('libcrypto')
zlib_dep = dependency('zlib')       # CRC-32 of av_binfile sections; Debian: zlib1g-dev
soxr_dep = dependency('soxr')       # av_resample.c; Debian: libsoxr-dev
cairo_dep = dependency('cairo')     # av_render.c drawing and PNG; Debian: libcairo2-dev
lib_deps = [m_dep, jansson_dep, thread_dep, libcrypto_dep, opus_dep, sndfile_dep, zlib_dep,
            soxr_dep, cairo_dep]
if pocketsphinx_dep.found()
  lib_sources += files('av_keywords.c')
  lib_deps += pocketsphinx_dep
endif

libavatar = static_library('avatar', lib_sources,
  include_directories : config_inc,
  dependencies : lib_deps)

libavatar_dep = declare_dependency(
  link_with : libavatar,
  include_directories : include_directories('.'),
  dependencies : lib_deps)
