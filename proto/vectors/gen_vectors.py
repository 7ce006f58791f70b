#!/usr/bin/env python3
"""gen_vectors.py: writes proto/vectors/vectors.json, the avatar.v1 test vectors.

The vectors are computed here from proto/PROTOCOL.md with Python's standard
library alone (struct, json, hmac), independently of the C codec and the JS
twin, so both are checked against the specification rather than against each
other or themselves. The tests (tests/unit/test_proto.c, tests/js/test_proto.mjs)
read the committed file; this script only regenerates it after a deliberate
protocol change:

    python3 proto/vectors/gen_vectors.py > proto/vectors/vectors.json
    python3 proto/vectors/gen_vectors.py --check proto/vectors/vectors.json

The second form (a unit test) fails when the committed file is stale.

Case kinds:
  binary  hex + decoded (encode must give exactly hex, decode exactly decoded;
          decode_only: only the decode direction, e.g. reserved bits set),
          or hex + error (+ mentions: a fragment the error message contains).
  json    text + decoded (the canonical message: what parsing gives and what
          building it back gives), or text + error (+ mentions: the field path).
  token   token + secret + now + decoded (minting decoded with secret gives
          exactly token; verifying gives decoded), or an error and a status;
          checks: hello (room, avatar, role) against the verified token.
  dir     optional on binary/json: "to_server" or "to_client" = who reads it.
"""
import base64
import hashlib
import hmac
import json
import struct
import sys

CASES = []


def case(**kw):
    CASES.append(kw)


# ==== Binary frames ====

AUDIO, EVENTS, RELAY, TELEMETRY = 0x01, 0x81, 0x82, 0x83
END_OF_TALK = 0x01
SPEAKING, INTERRUPT, KEYWORD, REQUESTED, HAS_AUDIO_SEQ = 1, 2, 4, 8, 16
VOICED, TSPEAKING = 1, 2
TIME_MAX = 2**53 - 1


def opus(toc, *rest, size=12):
    """A packet with the given TOC (and count byte), padded with payload bytes."""
    head = bytes([toc, *rest])
    return head + bytes((0x11 * (i + 1)) & 0xFF for i in range(size - len(head)))


def audio(flags, duration, seq, packet):
    return struct.pack('<BBHI', AUDIO, flags, duration, seq) + packet


def audio_dec(flags, duration, seq, packet):
    return {'type': 'audio', 'flags': flags, 'duration': duration, 'seq': seq, 'opus': packet.hex()}


def event_rec(e, reserved=0):
    return struct.pack('<IIIIQHH', e['avatar'], e['segment'], e['frame'], e['audio_seq'],
                       e['start_time'], e['flags'], reserved)


def events(evs, reserved=0, rec_reserved=0):
    return struct.pack('<BBH', EVENTS, reserved, len(evs)) + b''.join(
        event_rec(e, rec_reserved) for e in evs)


def ev(avatar, segment, frame, audio_seq, start_time, flags):
    return {'avatar': avatar, 'segment': segment, 'frame': frame, 'audio_seq': audio_seq,
            'start_time': start_time, 'flags': flags}


def relay(flags, duration, avatar, time, seq, packet):
    return struct.pack('<BBHIQI', RELAY, flags, duration, avatar, time, seq) + packet


def relay_dec(flags, duration, avatar, time, seq, packet):
    return {'type': 'relay', 'flags': flags, 'duration': duration, 'avatar': avatar,
            'time': time, 'seq': seq, 'opus': packet.hex()}


def telemetry(flags, avatar, time, pitch, intensity, belief, nstates=None):
    n = len(belief) if nstates is None else nstates
    return struct.pack('<BBHIQff', TELEMETRY, flags, n, avatar, time, pitch, intensity) + \
        b''.join(struct.pack('<f', b) for b in belief)


def telemetry_dec(flags, avatar, time, pitch, intensity, belief):
    return {'type': 'telemetry', 'flags': flags, 'avatar': avatar, 'time': time,
            'pitch': pitch, 'intensity': intensity, 'belief': belief}


def binary(name, data, decoded, **kw):
    case(name=name, kind='binary', hex=data.hex(), decoded=decoded, **kw)


def binary_bad(name, data, error, mentions, **kw):
    case(name=name, kind='binary', hex=data.hex(), error=error, mentions=mentions, **kw)


SILK_WB_20 = 9 << 3        # SILK wideband, 20 ms, mono, one frame
CELT_FB_20 = 31 << 3       # CELT fullband, 20 ms
HYBRID_SWB_10 = 12 << 3    # hybrid super-wideband, 10 ms
CELT_NB_5 = 17 << 3        # CELT narrowband, 5 ms


def binary_cases():
    p20 = opus(SILK_WB_20, size=40)
    binary('audio_silk_20ms', audio(0, 960, 1, p20), audio_dec(0, 960, 1, p20))
    p40 = opus(CELT_FB_20 | 1, size=61)
    binary('audio_two_frames_end_of_talk_seq_wrap', audio(END_OF_TALK, 1920, 0xFFFFFFFF, p40),
           audio_dec(END_OF_TALK, 1920, 0xFFFFFFFF, p40),
           note='code 1: two 20 ms frames; the last sequence number before the wrap to 0')
    p60 = opus(CELT_FB_20 | 3, 3, size=90)
    binary('audio_code3_three_frames_60ms', audio(0, 2880, 77, p60), audio_dec(0, 2880, 77, p60))
    p10 = opus(HYBRID_SWB_10, size=20)
    binary('audio_hybrid_10ms', audio(0, 480, 2, p10), audio_dec(0, 480, 2, p10))
    binary('audio_bare_end_of_talk', audio(END_OF_TALK, 0, 42, b''),
           audio_dec(END_OF_TALK, 0, 42, b''))
    p1 = opus(SILK_WB_20, size=1)
    binary('audio_one_byte_packet', audio(0, 960, 3, p1), audio_dec(0, 960, 3, p1),
           note='a TOC byte alone is a valid (DTX-like) packet')
    binary('audio_unknown_flag_bits_kept', audio(0x81, 960, 9, p20), audio_dec(0x81, 960, 9, p20),
           note='undefined flag bits are carried, and ignored by receivers')

    binary_bad('audio_short_header', audio(0, 960, 1, b'')[:7], 'bad_frame', 'header')
    binary_bad('audio_duration_disagrees_with_toc', audio(0, 480, 1, p20), 'bad_frame', 'TOC')
    binary_bad('audio_stereo', audio(0, 960, 1, opus(SILK_WB_20 | 4)), 'bad_frame', 'stereo')
    binary_bad('audio_5ms_too_short', audio(0, 240, 1, opus(CELT_NB_5)), 'bad_frame', 'duration')
    binary_bad('audio_80ms_too_long', audio(0, 3840, 1, opus(CELT_FB_20 | 3, 4)), 'bad_frame',
               'duration')
    binary_bad('audio_duration_not_a_multiple', audio(0, 1000, 1, p20), 'bad_frame', 'duration')
    binary_bad('audio_empty_without_end_of_talk', audio(0, 0, 1, b''), 'bad_frame', 'empty')
    binary_bad('audio_empty_with_duration', audio(END_OF_TALK, 960, 1, b''), 'bad_frame', 'empty')
    binary_bad('audio_code3_without_count', audio(0, 960, 1, bytes([CELT_FB_20 | 3])), 'bad_frame',
               'TOC')
    binary_bad('audio_code3_zero_frames', audio(0, 960, 1, opus(CELT_FB_20 | 3, 0)), 'bad_frame',
               'TOC')
    binary_bad('audio_packet_over_4000_bytes', audio(0, 960, 1, opus(SILK_WB_20, size=4001)),
               'bad_frame', '4000')
    binary_bad('audio_sent_to_a_client', audio(0, 960, 1, p20), 'unknown_type', '0x01',
               dir='to_client')

    e1 = [ev(3, 120, 0, 17, 1234567890, SPEAKING | HAS_AUDIO_SEQ)]
    binary('events_one', events(e1), {'type': 'events', 'events': e1})
    e3 = [ev(1, 0, 0, 0, 0, 0),
          ev(2, 4000000000, 12, 0xFFFFFFFF, 5000000, INTERRUPT | KEYWORD | SPEAKING | HAS_AUDIO_SEQ),
          ev(0xFFFFFFFF, 7, 3, 0, TIME_MAX, REQUESTED)]
    binary('events_three', events(e3), {'type': 'events', 'events': e3},
           note='limits: u32 maxima, start_time 2^53 - 1')
    binary('events_reserved_bytes_ignored', events(e1, reserved=0x55, rec_reserved=0xBEEF),
           {'type': 'events', 'events': e1}, decode_only=True,
           note='reserved bytes are sent as 0 and ignored on receipt')

    binary_bad('events_short_header', events(e1)[:3], 'bad_frame', 'header')
    binary_bad('events_zero_count', events([]), 'bad_frame', 'count')
    binary_bad('events_count_over_1024', struct.pack('<BBH', EVENTS, 0, 1025), 'bad_frame', 'count')
    binary_bad('events_count_says_two_one_record', events(e1 * 2)[:4 + 28], 'bad_frame', 'needs')
    binary_bad('events_trailing_byte', events(e1) + b'\0', 'bad_frame', 'needs')
    binary_bad('events_start_time_2_53', events([ev(1, 1, 0, 0, 2**53, 0)]), 'bad_frame',
               'start_time')
    binary_bad('events_sent_to_the_server', events(e1), 'unknown_type', '0x81', dir='to_server')

    binary('relay_silk_20ms', relay(0, 960, 7, 5000000, 100, p20),
           relay_dec(0, 960, 7, 5000000, 100, p20))
    binary('relay_bare_end_of_talk', relay(END_OF_TALK, 0, 7, 5020000, 101, b''),
           relay_dec(END_OF_TALK, 0, 7, 5020000, 101, b''))
    binary_bad('relay_short_header', relay(0, 960, 7, 1, 1, b'')[:19], 'bad_frame', 'header')
    binary_bad('relay_time_2_53', relay(0, 960, 7, 2**53, 1, p20), 'bad_frame', 'time')
    binary_bad('relay_duration_disagrees_with_toc', relay(0, 1920, 7, 1, 1, p20), 'bad_frame', 'TOC')

    b4 = [0.5, 0.25, 0.125, 0.125]
    binary('telemetry_four_states', telemetry(VOICED | TSPEAKING, 2, 66667, 181.25, -23.5, b4),
           telemetry_dec(VOICED | TSPEAKING, 2, 66667, 181.25, -23.5, b4))
    binary('telemetry_unvoiced_no_states', telemetry(0, 9, 0, 0.0, -60.0, []),
           telemetry_dec(0, 9, 0, 0.0, -60.0, []))
    binary_bad('telemetry_short_header', telemetry(0, 9, 0, 0.0, 0.0, [])[:23], 'bad_frame', 'header')
    binary_bad('telemetry_nstates_disagrees', telemetry(0, 9, 0, 0.0, 0.0, b4, nstates=5),
               'bad_frame', 'needs')
    binary_bad('telemetry_nstates_over_255', telemetry(0, 9, 0, 0.0, 0.0, [], nstates=256),
               'bad_frame', 'nstates')
    binary_bad('telemetry_belief_above_one', telemetry(0, 9, 0, 0.0, 0.0, [0.5, 1.5]), 'bad_frame',
               'belief[1]')
    binary_bad('telemetry_pitch_nan', telemetry(0, 9, 0, float('nan'), 0.0, []), 'bad_frame', 'pitch')
    binary_bad('telemetry_pitch_negative', telemetry(0, 9, 0, -1.0, 0.0, []), 'bad_frame', 'pitch')
    binary_bad('telemetry_intensity_infinite', telemetry(0, 9, 0, 100.0, float('inf'), []),
               'bad_frame', 'intensity')

    binary_bad('empty_frame', b'', 'bad_frame', 'empty')
    binary_bad('unknown_frame_type', bytes([0x7f, 0, 0, 0]), 'unknown_type', '0x7f')


# ==== JSON messages ====

def js(obj):
    return json.dumps(obj, ensure_ascii=False, separators=(',', ':'))


def msg(name, text, decoded, **kw):
    if not isinstance(text, str):
        text = js(text)
    case(name=name, kind='json', text=text, decoded=decoded, **kw)


def msg_same(name, obj, **kw):
    msg(name, obj, obj, **kw)


def msg_bad(name, text, error, mentions, **kw):
    if not isinstance(text, str):
        text = js(text)
    case(name=name, kind='json', text=text, error=error, mentions=mentions, **kw)


AV_ALICE = {'id': 1, 'name': 'alice', 'speaking': True, 'segment': 42, 'frame': 3,
            'start_time': 4966667}
AV_BOB = {'id': 2, 'name': 'bob', 'speaking': False}
LIB = {'name': 'default', 'url': '/library/lobby/', 'fps': 30,
       'hash': 'sha256:9f86d081884c7d659a2feaa0c55ad015a3bf4f1b2b0b822cd15d6c15b0f00a08',
       'segments': 812}
WELCOME = {'type': 'welcome', 'session': 's-5f3a', 'server_time': 5000000, 'lookahead_us': 150000,
           'playout_delay_us': 150000, 'max_message_bytes': 65536, 'role': 'both', 'avatar_id': 1,
           'relay': True, 'room': {'name': 'lobby', 'avatars': [AV_ALICE, AV_BOB]}, 'library': LIB,
           'styles': ['happy', 'sad', 'tired'], 'gestures': ['wave', 'point', 'shrug'],
           'keywords': ['hello', 'bye', 'no']}


def with_(obj, **changes):
    out = json.loads(json.dumps(obj))
    for k, v in changes.items():
        if v is None:
            out.pop(k, None)
        else:
            out[k] = v
    return out


def json_cases():
    hello = {'type': 'hello', 'room': 'lobby', 'role': 'speaker', 'avatar': 'alice',
             'token': 'eyJ2IjoxfQ.c2ln', 'client': 'avatar-web/0.1', 'telemetry': True}
    msg_same('hello_speaker_every_field', hello)
    msg_same('hello_listener_minimal', {'type': 'hello', 'room': 'lobby', 'role': 'listener'})
    msg('hello_unknown_fields_and_nulls',
        '{"type":"hello","room":"r.1_x-Y","role":"listener","avatar":null,"telemetry":false,'
        '"future":{"x":[1,2]},"v2_field":"ignored"}',
        {'type': 'hello', 'room': 'r.1_x-Y', 'role': 'listener'},
        note='unknown fields are ignored; null is absent; false telemetry is the default')
    msg_same('hello_both_utf8_avatar', {'type': 'hello', 'room': 'lobby', 'role': 'both',
                                        'avatar': 'Zoë 🎤'})
    msg_same('style_two_tones', {'type': 'style', 'weights': {'happy': 0.75, 'tired': 0.25}})
    msg_same('style_neutral', {'type': 'style', 'weights': {}})
    msg_same('gesture_wave', {'type': 'gesture', 'name': 'wave'})
    msg_same('ping', {'type': 'ping', 'client_time': 12345.678})
    msg_same('ping_negative_integer_time', {'type': 'ping', 'client_time': -1000})
    # PROTOCOL.md: client_time is echoed unchanged, as the number's text
    msg('ping_19_digit_nanoseconds', '{"type":"ping","client_time":1766102400123456789}',
        {'type': 'ping', 'client_time': 1766102400123456789},
        client_time_text='1766102400123456789',
        note='no double holds it: the pong echoes the text, 1766102400123456789')
    msg('ping_integer_stays_integer', '{"type":"ping","client_time":5}',
        {'type': 'ping', 'client_time': 5}, client_time_text='5')
    msg('ping_exponent_text_kept', '{"type": "ping", "client_time" : 1.50e3 }',
        {'type': 'ping', 'client_time': 1500}, client_time_text='1.50e3',
        note='the pong says 1.50e3, not 1500.0')
    msg('ping_duplicate_key_last_counts', '{"type":"ping","client_time":1,"client_time":2}',
        {'type': 'ping', 'client_time': 2}, client_time_text='2')
    # PROTOCOL.md: a request's optional id comes back in the error answering it
    msg_same('style_with_request_id', {'type': 'style', 'weights': {'happy': 1}, 'id': 'req-7'})
    msg_same('gesture_with_request_id', {'type': 'gesture', 'name': 'wave', 'id': '42'})

    msg_bad('not_json', '{"type":"hello",', 'bad_message', 'JSON')
    msg_bad('not_an_object', '[1,2]', 'bad_message', 'object')
    msg_bad('missing_type', {'room': 'lobby'}, 'bad_message', "'type'")
    msg_bad('type_not_a_string', {'type': 5}, 'bad_message', "'type'")
    msg_bad('unknown_type', {'type': 'dance'}, 'unknown_type', 'dance')
    msg_bad('hello_missing_room', {'type': 'hello', 'role': 'listener'}, 'bad_message', "'room'")
    msg_bad('hello_room_with_space', {'type': 'hello', 'room': 'lob by', 'role': 'listener'},
            'bad_message', "'room'")
    msg_bad('hello_room_65_chars', {'type': 'hello', 'room': 'r' * 65, 'role': 'listener'},
            'bad_message', "'room'")
    msg_bad('hello_bad_role', {'type': 'hello', 'room': 'lobby', 'role': 'admin'}, 'bad_message',
            "'role'")
    msg_bad('hello_speaker_without_avatar', {'type': 'hello', 'room': 'lobby', 'role': 'speaker'},
            'bad_message', "'avatar'")
    msg_bad('hello_avatar_control_character',
            {'type': 'hello', 'room': 'lobby', 'role': 'both', 'avatar': 'al\u0007ice'},
            'bad_message', "'avatar'")
    msg_bad('hello_avatar_65_bytes',
            {'type': 'hello', 'room': 'lobby', 'role': 'both', 'avatar': 'é' * 33},
            'bad_message', "'avatar'", note='the limit is in UTF-8 bytes, not characters')
    msg_bad('hello_telemetry_not_bool', with_(hello, telemetry='yes'), 'bad_message', "'telemetry'")
    msg_same('hello_listener_batch', {'type': 'hello', 'room': 'lobby', 'role': 'listener',
                                      'batch': True})
    msg_bad('hello_batch_not_bool', {'type': 'hello', 'room': 'lobby', 'role': 'listener',
                                     'batch': 1}, 'bad_message', "'batch'")
    msg_bad('hello_token_not_a_string', with_(hello, token=5), 'bad_message', "'token'")
    msg_bad('hello_token_empty', with_(hello, token=''), 'bad_message', "'token'")
    msg_bad('style_weight_above_one', {'type': 'style', 'weights': {'happy': 1.5}}, 'bad_message',
            "'weights.happy'")
    msg_bad('style_weight_not_a_number', {'type': 'style', 'weights': {'happy': '1'}},
            'bad_message', "'weights.happy'")
    msg_bad('style_bad_tone_name', {'type': 'style', 'weights': {'ha ppy': 0.5}}, 'bad_message',
            "'weights'")
    msg_bad('style_weights_missing', {'type': 'style'}, 'bad_message', "'weights'")
    msg_bad('style_weights_array', {'type': 'style', 'weights': [0.5]}, 'bad_message', "'weights'")
    msg_bad('style_33_tones', {'type': 'style', 'weights': {f't{i}': 0.1 for i in range(33)}},
            'bad_message', "'weights'")
    msg_bad('gesture_missing_name', {'type': 'gesture'}, 'bad_message', "'name'")
    msg_bad('ping_time_string', {'type': 'ping', 'client_time': '5'}, 'bad_message',
            "'client_time'")
    msg_bad('welcome_sent_to_the_server', WELCOME, 'unknown_type', 'welcome', dir='to_server')
    msg_bad('hello_sent_to_a_client', hello, 'unknown_type', 'hello', dir='to_client')

    # Gateways and RTP (PROTOCOL.md): a trusted backend declares RTP streams
    msg_same('hello_gateway', {'type': 'hello', 'room': 'lobby', 'role': 'gateway',
                               'token': 'eyJ2IjoxfQ.c2ln'})
    declare = {'type': 'declare', 'ssrc': 3735928559, 'room': 'lobby', 'avatar': 'alice',
               'payload_type': 111, 'source': '10.0.0.7:5004', 'id': 'd1'}
    msg_same('declare_every_field', declare)
    msg_same('declare_minimal_ipv6', {'type': 'declare', 'ssrc': 0, 'avatar': 'Zoë',
                                      'payload_type': 96, 'source': '[2001:db8::1]:40000'})
    msg_same('undeclare', {'type': 'undeclare', 'ssrc': 3735928559})
    msg_same('declared', {'type': 'declared', 'ssrc': 3735928559, 'avatar_id': 7,
                          'avatar': 'alice', 'room': 'lobby', 'id': 'd1'})
    msg_same('gesture_for_a_stream', {'type': 'gesture', 'name': 'wave', 'ssrc': 42})
    msg_same('style_for_a_stream', {'type': 'style', 'weights': {'happy': 1}, 'ssrc': 42})
    msg_bad('declare_ssrc_too_big', with_(declare, ssrc=4294967296), 'bad_message', "'ssrc'")
    msg_bad('declare_payload_type_128', with_(declare, payload_type=128), 'bad_message',
            "'payload_type'")
    msg_bad('declare_missing_avatar', with_(declare, avatar=None), 'bad_message', "'avatar'")
    msg_bad('declare_source_without_port', with_(declare, source='10.0.0.7'), 'bad_message',
            "'source'")
    msg_bad('declare_source_port_0', with_(declare, source='10.0.0.7:0'), 'bad_message',
            "'source'")
    msg_bad('declare_source_bare_ipv6', with_(declare, source='2001:db8::1:5004'), 'bad_message',
            "'source'", note='an IPv6 address goes in brackets, or its port is ambiguous')
    msg_bad('declared_sent_to_the_server', {'type': 'declared', 'ssrc': 1, 'avatar_id': 7,
                                            'avatar': 'a', 'room': 'lobby'},
            'unknown_type', 'declared', dir='to_server')

    msg_same('welcome_full', WELCOME)
    minimal = {'type': 'welcome', 'session': 's-1', 'server_time': 0, 'lookahead_us': 0,
               'playout_delay_us': 0, 'max_message_bytes': 4096, 'role': 'listener',
               'relay': False, 'room': {'name': 'lobby', 'avatars': []}, 'library': LIB}
    msg('welcome_listener_minimal', minimal,
        with_(minimal, styles=[], gestures=[], keywords=[]),
        note='absent lists are empty; the canonical form writes them')
    msg('welcome_integral_reals_are_integers',
        js(with_(WELCOME, styles=None, gestures=None, keywords=None)).replace(
            '"server_time":5000000', '"server_time":5000000.0').replace(
            '"segments":812', '"segments":8.12e2'),
        WELCOME | {'styles': [], 'gestures': [], 'keywords': []},
        note='a JavaScript peer cannot tell 5000000.0 from 5000000')
    msg_same('joined', {'type': 'joined', 'avatar': AV_BOB})
    msg_same('joined_with_state', {'type': 'joined', 'avatar': AV_ALICE})
    msg_same('left', {'type': 'left', 'avatar': 4})
    msg_same('speaking', {'type': 'speaking', 'avatar': 4, 'speaking': True, 'time': 5120000})
    msg_same('keyword', {'type': 'keyword', 'avatar': 4, 'word': 'hello', 'time': 1000000,
                         'end_time': 1400000})
    msg_same('pong', {'type': 'pong', 'client_time': 12345.678, 'server_time': 987654321})
    msg_same('error_bad_frame', {'type': 'error', 'code': 3, 'name': 'bad_frame',
                                 'message': 'audio frame: 7 bytes, shorter than its 8-byte header',
                                 'fatal': False})
    msg_same('error_answering_a_request', {'type': 'error', 'code': 22,
                                           'name': 'unknown_gesture',
                                           'message': "room 'lobby' has no gesture 'dab'",
                                           'fatal': False, 'id': '42'})
    msg_same('error_answering_an_audio_frame', {'type': 'error', 'code': 20,
                                                'name': 'rate_limited', 'message': 'too fast',
                                                'fatal': False, 'seq': 4294967295})
    msg_same('error_bad_hello_is_fatal', {'type': 'error', 'code': 1, 'name': 'bad_message',
                                          'message': "hello: field 'room' is missing",
                                          'fatal': True},
             note='bad_message is not fatal, except for a hello: then fatal is true')
    msg_same('error_from_a_later_version', {'type': 'error', 'code': 100, 'name': 'future_thing',
                                            'message': '', 'fatal': True},
             note='unknown codes are accepted; fatal says what happens next')

    av = WELCOME['room']['avatars']
    msg_bad('welcome_avatar_without_name',
            with_(WELCOME, room={'name': 'lobby', 'avatars': [av[0], {'id': 2, 'speaking': False}]}),
            'bad_message', "'room.avatars[1].name'")
    msg_bad('welcome_state_without_frame',
            with_(WELCOME, room={'name': 'lobby', 'avatars': [with_(av[0], frame=None)]}),
            'bad_message', "'room.avatars[0].frame'",
            note='segment, frame and start_time come together or not at all')
    msg_bad('welcome_avatar_not_an_object', with_(WELCOME, room={'name': 'lobby', 'avatars': [1]}),
            'bad_message', "'room.avatars[0]'")
    msg_bad('welcome_speaker_without_avatar_id', with_(WELCOME, avatar_id=None), 'bad_message',
            "'avatar_id'")
    msg_bad('welcome_fps_zero', with_(WELCOME, library=with_(LIB, fps=0)), 'bad_message',
            "'library.fps'")
    msg_bad('welcome_library_missing_hash', with_(WELCOME, library=with_(LIB, hash=None)),
            'bad_message', "'library.hash'")
    msg_bad('welcome_server_time_2_53', with_(WELCOME, server_time=2**53), 'bad_message',
            "'server_time'")
    msg_bad('welcome_fractional_time', with_(WELCOME, server_time=1.5), 'bad_message',
            "'server_time'")
    msg_bad('welcome_negative_lookahead', with_(WELCOME, lookahead_us=-1), 'bad_message',
            "'lookahead_us'")
    msg_bad('welcome_lookahead_over_10_s', with_(WELCOME, lookahead_us=10000001), 'bad_message',
            "'lookahead_us'")
    msg_bad('welcome_bad_style_entry', with_(WELCOME, styles=['happy', 5]), 'bad_message',
            "'styles[1]'")
    msg_bad('welcome_max_message_under_4096', with_(WELCOME, max_message_bytes=4095),
            'bad_message', "'max_message_bytes'")
    msg_bad('welcome_relay_missing', with_(WELCOME, relay=None), 'bad_message', "'relay'")
    msg_bad('keyword_ends_before_it_starts',
            {'type': 'keyword', 'avatar': 4, 'word': 'hi', 'time': 10, 'end_time': 9},
            'bad_message', "'end_time'")
    msg_bad('error_name_disagrees_with_code',
            {'type': 'error', 'code': 3, 'name': 'bad_token', 'message': '', 'fatal': True},
            'bad_message', "'name'")
    msg_bad('error_code_zero', {'type': 'error', 'code': 0, 'name': 'ok', 'message': '',
                                'fatal': False}, 'bad_message', "'code'")
    msg_bad('gesture_request_id_empty', {'type': 'gesture', 'name': 'wave', 'id': ''},
            'bad_message', "'id'")
    msg_bad('style_request_id_65_bytes', {'type': 'style', 'weights': {}, 'id': 'x' * 65},
            'bad_message', "'id'")
    msg_bad('error_seq_over_u32', {'type': 'error', 'code': 3, 'name': 'bad_frame', 'message': '',
                                   'fatal': False, 'seq': 2**32}, 'bad_message', "'seq'")
    msg_bad('left_avatar_over_u32', {'type': 'left', 'avatar': 2**32}, 'bad_message', "'avatar'")


# ==== Tokens ====

SECRET = 'test-secret-not-for-production'


def b64url(data):
    return base64.urlsafe_b64encode(data).rstrip(b'=').decode()


def mint(payload_text, secret=SECRET):
    p = b64url(payload_text.encode())
    mac = hmac.new(secret.encode(), p.encode(), hashlib.sha256).digest()
    return p + '.' + b64url(mac)


def payload(room, avatar, role, exp, v=1):
    d = {'v': v, 'room': room}
    if avatar:
        d['avatar'] = avatar
    d['role'] = role
    d['exp'] = exp
    return js(d)


def token(name, room, avatar, role, exp, now, checks=()):
    case(name=name, kind='token', secret=SECRET, now=now,
         token=mint(payload(room, avatar, role, exp)),
         decoded={'room': room, 'avatar': avatar, 'role': role, 'expires': exp},
         checks=list(checks))


def token_bad(name, tok, now, status, error, secret=SECRET, **kw):
    case(name=name, kind='token', secret=secret, now=now, token=tok, status=status, error=error,
         **kw)


def check(room, avatar, role, error=None):
    return {'room': room, 'avatar': avatar, 'role': role, 'error': error}


def token_cases():
    exp, now = 1700003600, 1700000000
    token('token_speaker', 'lobby', 'alice', 'speaker', exp, now, checks=[
        check('lobby', 'alice', 'speaker'),
        check('other', 'alice', 'speaker', 'wrong_room'),
        check('lobby', 'bob', 'speaker', 'wrong_avatar'),
        check('lobby', 'alice', 'both', 'wrong_role'),
        check('lobby', None, 'listener', 'wrong_role'),
    ])
    token('token_listener', 'lobby', '', 'listener', exp, now, checks=[
        check('lobby', None, 'listener'),
        check('lobby', 'mallory', 'speaker', 'wrong_role'),
    ])
    token('token_gateway', 'lobby', '', 'gateway', exp, now, checks=[
        check('lobby', None, 'gateway'),
        check('lobby', None, 'listener'),
        check('lobby', 'alice', 'speaker', 'wrong_role'),
        check('other', None, 'gateway', 'wrong_room'),
    ])
    token('token_both_utf8_avatar', 'room-2', 'Zoë', 'both', exp, exp - 1, checks=[
        check('room-2', 'Zoë', 'speaker'),
        check('room-2', None, 'listener'),
        check('room-2', 'Zoë', 'both'),
        check('room-2', 'Zoe', 'both', 'wrong_avatar'),
    ])
    good = mint(payload('lobby', 'alice', 'speaker', exp))
    p, m = good.split('.')
    token_bad('token_expired_at_its_second', good, exp, 'expired', 'token_expired',
              decoded={'room': 'lobby', 'avatar': 'alice', 'role': 'speaker', 'expires': exp})
    token_bad('token_wrong_secret', good, now, 'bad_mac', 'bad_token', secret='another-secret')
    token_bad('token_tampered_payload', b64url(payload('lobbz', 'alice', 'speaker', exp).encode())
              + '.' + m, now, 'bad_mac', 'bad_token')
    token_bad('token_longer_expiry_forged', b64url(payload('lobby', 'alice', 'speaker', exp * 2)
              .encode()) + '.' + m, now, 'bad_mac', 'bad_token')
    token_bad('token_tampered_mac', p + '.' + ('B' if m[0] == 'A' else 'A') + m[1:], now,
              'bad_mac', 'bad_token')
    token_bad('token_no_dot', p + m, now, 'malformed', 'bad_token')
    token_bad('token_two_dots', good + '.x', now, 'malformed', 'bad_token')
    token_bad('token_padding', p + '.' + m + '=', now, 'malformed', 'bad_token')
    token_bad('token_standard_base64_char', p + '.' + '+' + m[1:], now, 'malformed', 'bad_token')
    token_bad('token_short_mac', p + '.' + m[:-1], now, 'malformed', 'bad_token')
    last = 'ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789-_'.index(m[-1])
    token_bad('token_mac_stray_bits', p + '.' + m[:-1] +
              'ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789-_'[last ^ 1], now,
              'malformed', 'bad_token', note='32 bytes leave 2 unused bits in the last character')
    token_bad('token_empty', '', now, 'malformed', 'bad_token')
    token_bad('token_version_2', mint(payload('lobby', 'alice', 'speaker', exp, v=2)), now,
              'malformed', 'bad_token')
    token_bad('token_payload_not_json', mint('not json'), now, 'malformed', 'bad_token')
    token_bad('token_speaker_without_avatar', mint(payload('lobby', '', 'speaker', exp)), now,
              'malformed', 'bad_token')
    token_bad('token_bad_room', mint(payload('lob by', 'a', 'speaker', exp)), now, 'malformed',
              'bad_token')
    token_bad('token_bad_role', mint(payload('lobby', 'a', 'admin', exp)), now, 'malformed',
              'bad_token')
    # exp: any JSON number equal to an integer (PROTOCOL.md, JSON rules)
    exp_text = '{"v":1,"room":"lobby","avatar":"alice","role":"speaker","exp":5.0e9}'
    case(name='token_exp_as_real', kind='token', secret=SECRET, now=now, token=mint(exp_text),
         decoded={'room': 'lobby', 'avatar': 'alice', 'role': 'speaker', 'expires': 5000000000},
         checks=[check('lobby', 'alice', 'speaker')], decode_only=True,
         note='5.0e9 is the integer 5000000000; minting writes 5000000000')
    token_bad('token_exp_fractional',
              mint('{"v":1,"room":"lobby","avatar":"alice","role":"speaker","exp":1700003600.5}'),
              now, 'malformed', 'bad_token')
    case(name='token_version_as_real', kind='token', secret=SECRET, now=now,
         token=mint('{"v":1.0,"room":"lobby","role":"listener","exp":5e9}'),
         decoded={'room': 'lobby', 'avatar': '', 'role': 'listener', 'expires': 5000000000},
         checks=[check('lobby', '', 'listener')], decode_only=True, note='v 1.0 is the integer 1')


# ==== Error codes (PROTOCOL.md, "Errors"): number, name, fatal ====

ERRORS = [
    (1, 'bad_message', False), (2, 'unknown_type', False), (3, 'bad_frame', False),
    (4, 'message_too_large', True), (5, 'binary_before_hello', True), (6, 'hello_expected', True),
    (7, 'duplicate_hello', False), (8, 'hello_timeout', True), (9, 'bad_token', True),
    (10, 'token_expired', True), (11, 'wrong_room', True), (12, 'wrong_avatar', True),
    (13, 'wrong_role', True), (14, 'no_such_room', True), (15, 'avatar_taken', True),
    (16, 'room_full', True), (17, 'server_full', True), (18, 'not_speaker', False),
    (19, 'bad_audio', False), (20, 'rate_limited', False), (21, 'unknown_style', False),
    (22, 'unknown_gesture', False), (23, 'slow_consumer', True), (24, 'shutting_down', True),
    (25, 'internal', True), (26, 'bad_stream', False),
]


# ==== Batches (server text frames to a client that said hello.batch) ====

def batch(name, text, decoded, **kw):
    if not isinstance(text, str):
        text = js(text)
    case(name=name, kind='batch', dir='to_client', text=text, decoded=decoded, **kw)


def batch_bad(name, text, error, mentions, **kw):
    if not isinstance(text, str):
        text = js(text)
    case(name=name, kind='batch', dir='to_client', text=text, error=error, mentions=mentions, **kw)


def batch_cases():
    joined = {'type': 'joined', 'avatar': AV_BOB}
    speaking = {'type': 'speaking', 'avatar': 2, 'speaking': True, 'time': 5120000}
    left = {'type': 'left', 'avatar': 2}
    batch('batch_three_in_order', [joined, speaking, left], [joined, speaking, left],
          note='handled in order, as three frames would be')
    batch('batch_of_one', [speaking], [speaking])
    batch('batch_plain_object', speaking, [speaking],
          note='a client that asked for batches still gets single messages too')
    batch_bad('batch_empty', [], 'bad_message', '1 to 1024')
    batch_bad('batch_over_1024', [left] * 1025, 'bad_message', '1 to 1024')
    batch_bad('batch_bad_element', [joined, {'type': 'speaking', 'avatar': 2, 'speaking': True}],
              'bad_message', 'element 1')
    batch_bad('batch_element_not_object', [joined, 7], 'bad_message', 'element 1')
    batch_bad('batch_client_message', [joined, {'type': 'ping', 'client_time': 1}],
              'unknown_type', 'element 1')


# ==== Motion library manifests (PROTOCOL.md, "Motion library") ====

MANIFESTS = []

COLUMNS = ['clip', 'first', 'last', 'active', 'interrupt1', 'interrupt2', 'interrupt3']


def clip(name, frames, first_segment, segments):
    return {'name': name, 'file': f'clips/{name}.bvh', 'frames': frames,
            'frame_time': 1 / 30, 'unit_scale': 0.01, 'first_segment': first_segment,
            'segments': segments}


def manifest(name, doc, valid, note=None):
    m = {'name': name, 'manifest': doc, 'valid': valid}
    if note:
        m['note'] = note
    MANIFESTS.append(m)


def manifest_cases():
    # wave_01: 40 frames, two segments; frames are the clip's, ranges inclusive:
    # segment 0 plays frames 0..13 (14 frames), segment 1 frames 14..39.
    good = {'format': 'avatar-library', 'version': 1, 'name': 'tiny', 'fps': 30,
            'clips': [clip('wave_01', 40, 0, 2), clip('nod_01', 20, 2, 1)],
            'segment_columns': COLUMNS,
            'segments': [[0, 0, 13, False, 3, 7, 10], [0, 14, 39, True, 20, 27, 33],
                         [1, 0, 19, True, 5, 10, 15]]}
    manifest('manifest_two_clips', good, True,
             note='segment 1 cut at interruption frame 27 shows 14..27, 14 frames')
    manifest('manifest_interruption_frames_may_repeat',
             with_(good, segments=[[0, 0, 1, False, 0, 1, 1], [0, 2, 39, True, 2, 20, 39],
                                   [1, 0, 19, True, 5, 10, 15]]), True,
             note='a short segment: its interruption frames may be its first and last')
    manifest('manifest_wrong_format', with_(good, format='bvh-library'), False)
    manifest('manifest_version_2', with_(good, version=2), False)
    manifest('manifest_no_clips', with_(good, clips=[]), False)
    manifest('manifest_row_of_six', with_(good, segments=[[0, 0, 13, False, 3, 7]]), False)
    manifest('manifest_active_not_bool', with_(good, segments=[[0, 0, 13, 1, 3, 7, 10]]), False)
    manifest('manifest_negative_frame', with_(good, segments=[[0, -1, 13, False, 3, 7, 10]]), False)
    manifest('manifest_clip_without_frames',
             with_(good, clips=[with_(good['clips'][0], frames=None)]), False)
    manifest('manifest_absolute_clip_path',
             with_(good, clips=[with_(good['clips'][0], file='/etc/wave.bvh')]), False)
    manifest('manifest_columns_renamed',
             with_(good, segment_columns=['clip', 'start', 'end', 'active', 'i1', 'i2', 'i3']),
             False)


def main():
    manifest_cases()
    binary_cases()
    json_cases()
    batch_cases()
    token_cases()
    doc = {'protocol': 'avatar.v1',
           'generator': 'proto/vectors/gen_vectors.py (do not edit this file by hand)',
           'errors': [{'code': c, 'name': n, 'fatal': f} for c, n, f in ERRORS],
           'cases': CASES,
           'manifests': MANIFESTS}
    text = json.dumps(doc, ensure_ascii=False, indent=1) + '\n'
    if len(sys.argv) == 3 and sys.argv[1] == '--check':
        with open(sys.argv[2], encoding='utf-8') as f:
            if f.read() != text:
                print(f'{sys.argv[2]} is stale: regenerate it with {sys.argv[0]}', file=sys.stderr)
                return 1
        print(f'{sys.argv[2]}: {len(CASES)} cases, current')
        return 0
    sys.stdout.write(text)
    return 0


if __name__ == '__main__':
    sys.exit(main())
