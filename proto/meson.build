# proto/: the avatar.v1 wire protocol: its spec (PROTOCOL.md), the C codec
# (libavproto: binary frames, JSON messages, join tokens), the JS twin
# (avatar-proto.js) and the test vectors both are checked against (vectors/).
crypto_dep = dependency('libcrypto')

avproto_deps = [jansson_dep, crypto_dep, m_dep]

libavproto = static_library('avproto',
  files('av_proto.c', 'av_proto_msg.c', 'av_token.c'),
  dependencies : avproto_deps)

avproto_dep = declare_dependency(
  link_with : libavproto,
  include_directories : include_directories('.'),
  dependencies : avproto_deps)

proto_vectors = files('vectors' / 'vectors.json')
proto_vector_gen = files('vectors' / 'gen_vectors.py')
proto_js = files('avatar-proto.js')
