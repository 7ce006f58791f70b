# lib/: the method as a library (motion, prosody, inference, control).
# Pure computation and file formats: no sockets, no threads of its own.
#
# In layers, one static library each (lib/README.md, "Layout"). A layer is
# compiled with the include directories of the layers it uses and no others,
# so an include that goes up does not compile; `lib_layers` (a unit test,
# lib/check_layers.py) checks the whole include graph against this table and
# names any include that goes up, even one in a header no .c of its layer
# happens to include. Everything else uses the umbrella `libavatar_dep`.

libcrypto_dep = dependency('libcrypto')
zlib_dep = dependency('zlib')       # CRC-32 of av_binfile sections; Debian: zlib1g-dev
soxr_dep = dependency('soxr')       # av_resample.c; Debian: libsoxr-dev
cairo_dep = dependency('cairo')     # av_render.c drawing and PNG; Debian: libcairo2-dev

audio_sources = files(
  'audio/av_resample.c',
  'audio/av_audio_file.c',
  'audio/av_pitch.c',
  'audio/av_prosody.c',
  'audio/av_textgrid.c',
  'audio/av_opus.c',
  'audio/av_rttm.c',
)
audio_deps = [opus_dep, sndfile_dep, soxr_dep]
if pocketsphinx_dep.found()
  audio_sources += files('audio/av_keywords.c')
  audio_deps += pocketsphinx_dep
endif

# name, the layers it may include (directly below it), its sources, its
# external dependencies. In build order: a layer's uses come before it.
lib_layers = [
  ['base', [], files(
    'base/av_error.c',
    'base/av_fileio.c',
    'base/av_binfile.c',
    'base/av_hash.c',
    'base/av_linalg.c',
    'base/av_parallel.c',
  ), [m_dep, thread_dep, libcrypto_dep, zlib_dep]],
  ['motion', ['base'], files(
    'motion/av_bvh.c',
    'motion/av_npy.c',
    'motion/av_zeggs.c',
    'motion/av_motion_file.c',
    'motion/av_fk.c',
    'motion/av_trajectory.c',
    'motion/av_kinematics.c',
    'motion/av_segment.c',
    'motion/av_library.c',
    'motion/av_motion_stats.c',
    'motion/av_coupling.c',
    'motion/av_libcompare.c',
    'motion/av_render.c',
  ), [jansson_dep, cairo_dep]],
  ['audio', ['base'], audio_sources, audio_deps],
  ['inference', ['motion', 'audio'], files(
    'inference/av_kmeans.c',
    'inference/av_chain.c',
    'inference/av_hmm.c',
    'inference/av_gmm.c',
    'inference/av_lbfgs.c',
    'inference/av_crf.c',
    'inference/av_remap.c',
    'inference/av_timegrid.c',
    'inference/av_model.c',
    'inference/av_train.c',
    'inference/av_corpus.c',
  ), [jansson_dep]],
  ['control', ['inference'], files(
    'control/av_delta.c',
    'control/av_successor.c',
    'control/av_mdp.c',
    'control/av_dpsynth.c',
    'control/av_semantic.c',
    'control/av_style.c',
    'control/av_controller.c',
    'control/av_variety.c',
  ), [jansson_dep]],
  ['online', ['control'], files(
    'online/av_gesture.c',
    'online/av_loop_guard.c',
    'online/av_synth.c',
  ), []],
  ['gen', ['motion'], files(
    'gen/av_curve.c',
    'gen/av_humanoid.c',
    'gen/av_gen.c',
    'gen/av_gen_humanoid.c',
    'gen/av_gen_tentacles.c',
  ), [jansson_dep]],
]

# A layer's dependency carries its own include directory and, through the
# layers it uses, theirs: the include path of a layer is exactly what lies
# below it.
lib_layer_deps = {}
lib_all_layers = []
lib_layer_spec = []   # "name:use,use" for check_layers.py
foreach layer : lib_layers
  name = layer[0]
  uses = []
  foreach u : layer[1]
    uses += lib_layer_deps[u]
  endforeach
  layer_lib = static_library('avatar_' + name, layer[2],
    include_directories : [config_inc, include_directories(name)],
    implicit_include_directories : false,
    dependencies : uses + layer[3])
  lib_layer_deps += {name : declare_dependency(
    link_with : layer_lib,
    include_directories : include_directories(name),
    dependencies : uses + layer[3])}
  lib_all_layers += lib_layer_deps[name]
  lib_layer_spec += name + ':' + ','.join(layer[1])
endforeach

# The umbrella: server/, tests/ and the tools include "av_x.h" from any layer.
libavatar_dep = declare_dependency(dependencies : lib_all_layers)

test('lib_layers', python_prog,
  args : [files('check_layers.py'), meson.current_source_dir()] + lib_layer_spec,
  suite : 'unit')
