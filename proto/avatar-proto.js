// avatar-proto.js: the avatar.v1 wire protocol for JavaScript, the twin of
// the C codec in proto/av_proto*.{h,c}.
//
// The web client (and any other JS client) encodes and decodes the binary
// frames and validates and builds the JSON messages with it, by the same
// rules as the daemon: proto/PROTOCOL.md is the specification, and both
// codecs are checked against proto/vectors/vectors.json. An ES module with
// no dependencies: it runs in browsers and in node >= 20.
//
// Conventions:
// - Binary input may be an ArrayBuffer, a typed array or a DataView (a
//   WebSocket with binaryType = "arraybuffer" gives ArrayBuffers); encoders
//   return a Uint8Array. Decoded Opus packets are views into the input (no copy).
// - Server times are u64 microseconds on the wire, read as two u32 halves
//   into plain Numbers; the protocol keeps them below 2^53, so they are exact
//   (a larger value is a bad_frame). No BigInt is needed.
// - Every failure throws a ProtocolError whose .code is the protocol's error
//   number (.codeName its name) and whose message names the frame or message
//   and the field, as the C codec's does.
// - parseMessage/validateMessage return the canonical form of a message:
//   known fields only, in a fixed order, optional fields only when set.

export const SUBPROTOCOL = 'avatar.v1';
export const VERSION = 1;

// ==== Error codes ====

// [number, name, fatal]; never renumbered, only appended (PROTOCOL.md, "Errors").
const ERROR_TABLE = [
  [1, 'bad_message', false], [2, 'unknown_type', false], [3, 'bad_frame', false],
  [4, 'message_too_large', true], [5, 'binary_before_hello', true], [6, 'hello_expected', true],
  [7, 'duplicate_hello', false], [8, 'hello_timeout', true], [9, 'bad_token', true],
  [10, 'token_expired', true], [11, 'wrong_room', true], [12, 'wrong_avatar', true],
  [13, 'wrong_role', true], [14, 'no_such_room', true], [15, 'avatar_taken', true],
  [16, 'room_full', true], [17, 'server_full', true], [18, 'not_speaker', false],
  [19, 'bad_audio', false], [20, 'rate_limited', false], [21, 'unknown_style', false],
  [22, 'unknown_gesture', false], [23, 'slow_consumer', true], [24, 'shutting_down', true],
  [25, 'internal', true], [26, 'bad_stream', false],
];

export const ERRORS = Object.freeze(ERROR_TABLE.map(([code, name, fatal]) =>
  Object.freeze({ code, name, fatal })));
/** Error numbers by name: ERR.bad_frame === 3. */
export const ERR = Object.freeze(Object.fromEntries(ERROR_TABLE.map(([c, n]) => [n, c])));
/** A server closing a session for error C uses the WebSocket close code CLOSE_BASE + C. */
export const CLOSE_BASE = 4000;

export function codeName(code) {
  const e = ERRORS[code - 1];
  return e && e.code === code ? e.name : undefined;
}

/** Whether the server ends the session after this error; unknown codes count as fatal. */
export function codeFatal(code) {
  const e = ERRORS[code - 1];
  return e && e.code === code ? e.fatal : true;
}

export class ProtocolError extends Error {
  constructor(code, message) {
    super(message);
    this.name = 'ProtocolError';
    this.code = code;
    this.codeName = codeName(code);
  }
}

const fail = (code, msg) => { throw new ProtocolError(code, msg); };

// ==== Binary frames: constants ====

export const FRAME = Object.freeze({ AUDIO: 0x01, EVENTS: 0x81, RELAY: 0x82, TELEMETRY: 0x83 });
export const AUDIO_END_OF_TALK = 0x01;
export const EVENT = Object.freeze({
  SPEAKING: 0x0001, INTERRUPT: 0x0002, KEYWORD: 0x0004, REQUESTED: 0x0008, HAS_AUDIO_SEQ: 0x0010,
});
export const TELEMETRY = Object.freeze({ VOICED: 0x01, SPEAKING: 0x02 });

export const LIMITS = Object.freeze({
  AUDIO_HEADER: 8, RELAY_HEADER: 20, EVENTS_HEADER: 4, EVENT_SIZE: 28, TELEMETRY_HEADER: 24,
  OPUS_MAX: 4000, DURATION_MIN: 480, DURATION_MAX: 2880, DURATION_STEP: 120,
  EVENTS_MAX: 1024, STATES_MAX: 255, TIME_MAX: Number.MAX_SAFE_INTEGER,
  NAME_MAX: 64, TOKEN_MAX: 1024, SOURCE_MAX: 64, CLIENT_MAX: 128, TEXT_MAX: 1024, STYLES_MAX: 32,
  LIST_MAX: 1024, ROOM_AVATARS_MAX: 65535, DELAY_MAX: 10000000, MESSAGE_MIN: 4096,
});
const L = LIMITS;
const TWO32 = 4294967296;

function bytesOf(data) {
  if (data instanceof Uint8Array) return data;
  if (data instanceof ArrayBuffer) return new Uint8Array(data);
  if (ArrayBuffer.isView(data)) return new Uint8Array(data.buffer, data.byteOffset, data.byteLength);
  return fail(ERR.bad_frame, 'binary frame: not an ArrayBuffer or a typed array');
}

const viewOf = (b) => new DataView(b.buffer, b.byteOffset, b.byteLength);
const hex2 = (t) => '0x' + t.toString(16).padStart(2, '0');

function getTime(dv, off, what, field) {
  const lo = dv.getUint32(off, true), hi = dv.getUint32(off + 4, true);
  if (hi > 0x1fffff) fail(ERR.bad_frame, `${what} frame: ${field} is beyond 2^53 - 1 us`);
  return hi * TWO32 + lo;
}

function setTime(dv, off, t) {
  const hi = Math.floor(t / TWO32);
  dv.setUint32(off, t - hi * TWO32, true);
  dv.setUint32(off + 4, hi, true);
}

// Encoders check what C's types guarantee: integers of the field's width.
function uint(what, field, v, max) {
  if (!Number.isInteger(v) || v < 0 || v > max)
    fail(ERR.bad_frame, `${what} frame: ${field} must be an integer from 0 to ${max}`);
  return v;
}

function checkTime(what, field, t) {
  if (!Number.isInteger(t) || t < 0 || t > L.TIME_MAX)
    fail(ERR.bad_frame, `${what} frame: ${field} ${t} us is beyond 2^53 - 1 or not an integer`);
  return t;
}

/**
 * The frame's type byte if `dir` ('to_server', 'to_client' or 'any') may
 * receive it; throws unknown_type otherwise.
 */
export function frameType(data, dir = 'any') {
  const b = bytesOf(data);
  if (b.length === 0) fail(ERR.bad_frame, 'binary frame: empty, no type byte');
  const t = b[0];
  const toServer = t === FRAME.AUDIO;
  const toClient = t === FRAME.EVENTS || t === FRAME.RELAY || t === FRAME.TELEMETRY;
  if ((toServer && dir !== 'to_client') || (toClient && dir !== 'to_server')) return t;
  const who = dir === 'to_server' ? 'server' : dir === 'to_client' ? 'client' : 'protocol';
  return fail(ERR.unknown_type, `binary frame: type ${hex2(t)} is unknown to the ${who}`);
}

/** 48 kHz samples in an Opus packet from its TOC byte (RFC 6716 §3.1), or -1. */
export function opusSamples(packet) {
  const p = bytesOf(packet);
  if (p.length < 1) return -1;
  const config = p[0] >> 3;
  let frame;
  if (config < 12) frame = [480, 960, 1920, 2880][config & 3];
  else if (config < 16) frame = config & 1 ? 960 : 480;
  else frame = 120 << (config & 3);
  let count;
  switch (p[0] & 3) {
    case 0: count = 1; break;
    case 1: case 2: count = 2; break;
    default:
      if (p.length < 2) return -1;
      count = p[1] & 0x3f;
  }
  const samples = count * frame;
  return count >= 1 && samples <= 5760 ? samples : -1;
}

// The rules audio and relay frames share: the duration and the packet agree.
function checkPacket(what, flags, duration, opus) {
  if (opus.length > L.OPUS_MAX)
    fail(ERR.bad_frame, `${what} frame: opus packet of ${opus.length} bytes, more than ${L.OPUS_MAX}`);
  if (opus.length === 0) {
    if (!(flags & AUDIO_END_OF_TALK) || duration !== 0)
      fail(ERR.bad_frame, `${what} frame: empty opus packet without end-of-talk and duration 0`);
    return;
  }
  if (duration < L.DURATION_MIN || duration > L.DURATION_MAX || duration % L.DURATION_STEP)
    fail(ERR.bad_frame, `${what} frame: duration ${duration} is not a multiple of ` +
      `${L.DURATION_STEP} from ${L.DURATION_MIN} to ${L.DURATION_MAX} samples (10 to 60 ms at 48 kHz)`);
  if (opus[0] & 0x04)
    fail(ERR.bad_frame, `${what} frame: opus packet is stereo (TOC byte ${hex2(opus[0])}), mono expected`);
  const samples = opusSamples(opus);
  if (samples !== duration)
    fail(ERR.bad_frame, `${what} frame: duration ${duration} disagrees with the opus TOC (${samples} samples)`);
}

function checkHead(what, type, b, header) {
  if (b.length < header)
    fail(ERR.bad_frame, `${what} frame: ${b.length} bytes, shorter than its ${header}-byte header`);
  if (b[0] !== type)
    fail(ERR.bad_frame, `${what} frame: type byte ${hex2(b[0])}, expected ${hex2(type)}`);
}

// ==== Audio (client → server) ====

/** {flags, duration (48 kHz samples), seq, opus (bytes)} → Uint8Array. */
export function encodeAudio({ flags = 0, duration, seq, opus }) {
  const p = bytesOf(opus);
  uint('audio', 'flags', flags, 0xff);
  uint('audio', 'duration', duration, 0xffff);
  uint('audio', 'seq', seq, 0xffffffff);
  checkPacket('audio', flags, duration, p);
  const out = new Uint8Array(L.AUDIO_HEADER + p.length);
  const dv = viewOf(out);
  out[0] = FRAME.AUDIO;
  out[1] = flags;
  dv.setUint16(2, duration, true);
  dv.setUint32(4, seq, true);
  out.set(p, L.AUDIO_HEADER);
  return out;
}

export function decodeAudio(data) {
  const b = bytesOf(data);
  checkHead('audio', FRAME.AUDIO, b, L.AUDIO_HEADER);
  const dv = viewOf(b);
  const a = {
    type: 'audio', flags: b[1], duration: dv.getUint16(2, true), seq: dv.getUint32(4, true),
    opus: b.subarray(L.AUDIO_HEADER),
  };
  checkPacket('audio', a.flags, a.duration, a.opus);
  return a;
}

// ==== Gesture events (server → client) ====

function checkCount(n) {
  if (n < 1 || n > L.EVENTS_MAX)
    fail(ERR.bad_frame, `events frame: count ${n} is not from 1 to ${L.EVENTS_MAX}`);
}

/** [{avatar, segment, frame, audio_seq, start_time, flags}] → Uint8Array. */
export function encodeEvents(events) {
  checkCount(events.length);
  const out = new Uint8Array(L.EVENTS_HEADER + events.length * L.EVENT_SIZE);
  const dv = viewOf(out);
  out[0] = FRAME.EVENTS;
  dv.setUint16(2, events.length, true);
  events.forEach((e, i) => {
    const o = L.EVENTS_HEADER + i * L.EVENT_SIZE;
    dv.setUint32(o, uint('events', 'avatar', e.avatar, 0xffffffff), true);
    dv.setUint32(o + 4, uint('events', 'segment', e.segment, 0xffffffff), true);
    dv.setUint32(o + 8, uint('events', 'frame', e.frame, 0xffffffff), true);
    dv.setUint32(o + 12, uint('events', 'audio_seq', e.audio_seq ?? 0, 0xffffffff), true);
    setTime(dv, o + 16, checkTime('events', 'start_time', e.start_time));
    dv.setUint16(o + 24, uint('events', 'flags', e.flags ?? 0, 0xffff), true);
  });
  return out;
}

export function decodeEvents(data) {
  const b = bytesOf(data);
  checkHead('events', FRAME.EVENTS, b, L.EVENTS_HEADER);
  const dv = viewOf(b);
  const n = dv.getUint16(2, true);
  checkCount(n);
  const need = L.EVENTS_HEADER + n * L.EVENT_SIZE;
  if (b.length !== need)
    fail(ERR.bad_frame, `events frame: ${b.length} bytes, but count ${n} needs ${need}`);
  const events = [];
  for (let i = 0; i < n; i++) {
    const o = L.EVENTS_HEADER + i * L.EVENT_SIZE;
    events.push({
      avatar: dv.getUint32(o, true), segment: dv.getUint32(o + 4, true),
      frame: dv.getUint32(o + 8, true), audio_seq: dv.getUint32(o + 12, true),
      start_time: getTime(dv, o + 16, 'events', 'start_time'), flags: dv.getUint16(o + 24, true),
    });
  }
  return { type: 'events', events };
}

// ==== Relayed audio (server → client) ====

/** {flags, duration, avatar, time, seq, opus} → Uint8Array. */
export function encodeRelay({ flags = 0, duration, avatar, time, seq, opus }) {
  const p = bytesOf(opus);
  uint('relay', 'flags', flags, 0xff);
  uint('relay', 'duration', duration, 0xffff);
  checkPacket('relay', flags, duration, p);
  const out = new Uint8Array(L.RELAY_HEADER + p.length);
  const dv = viewOf(out);
  out[0] = FRAME.RELAY;
  out[1] = flags;
  dv.setUint16(2, duration, true);
  dv.setUint32(4, uint('relay', 'avatar', avatar, 0xffffffff), true);
  setTime(dv, 8, checkTime('relay', 'time', time));
  dv.setUint32(16, uint('relay', 'seq', seq, 0xffffffff), true);
  out.set(p, L.RELAY_HEADER);
  return out;
}

export function decodeRelay(data) {
  const b = bytesOf(data);
  checkHead('relay', FRAME.RELAY, b, L.RELAY_HEADER);
  const dv = viewOf(b);
  const r = {
    type: 'relay', flags: b[1], duration: dv.getUint16(2, true), avatar: dv.getUint32(4, true),
    time: getTime(dv, 8, 'relay', 'time'), seq: dv.getUint32(16, true),
    opus: b.subarray(L.RELAY_HEADER),
  };
  checkPacket('relay', r.flags, r.duration, r.opus);
  return r;
}

// ==== Telemetry (server → client) ====

function checkTelemetry(t) {
  if (!(Number.isFinite(t.pitch) && t.pitch >= 0))
    fail(ERR.bad_frame, `telemetry frame: pitch ${t.pitch} is not a finite number >= 0`);
  if (!Number.isFinite(t.intensity)) fail(ERR.bad_frame, 'telemetry frame: intensity is not finite');
  t.belief.forEach((p, i) => {
    if (!(p >= 0 && p <= 1))
      fail(ERR.bad_frame, `telemetry frame: belief[${i}] = ${p} is not in [0, 1]`);
  });
}

/** {flags, avatar, time, pitch (Hz), intensity (dB), belief: number[]} → Uint8Array. */
export function encodeTelemetry({ flags = 0, avatar, time, pitch, intensity, belief }) {
  if (belief.length > L.STATES_MAX)
    fail(ERR.bad_frame, `telemetry frame: nstates ${belief.length}, more than ${L.STATES_MAX}`);
  const f = { pitch: Math.fround(pitch), intensity: Math.fround(intensity),
    belief: Array.from(belief, Math.fround) };
  checkTime('telemetry', 'time', time);
  checkTelemetry(f);
  const out = new Uint8Array(L.TELEMETRY_HEADER + 4 * f.belief.length);
  const dv = viewOf(out);
  out[0] = FRAME.TELEMETRY;
  out[1] = uint('telemetry', 'flags', flags, 0xff);
  dv.setUint16(2, f.belief.length, true);
  dv.setUint32(4, uint('telemetry', 'avatar', avatar, 0xffffffff), true);
  setTime(dv, 8, time);
  dv.setFloat32(16, f.pitch, true);
  dv.setFloat32(20, f.intensity, true);
  f.belief.forEach((p, i) => dv.setFloat32(L.TELEMETRY_HEADER + 4 * i, p, true));
  return out;
}

export function decodeTelemetry(data) {
  const b = bytesOf(data);
  checkHead('telemetry', FRAME.TELEMETRY, b, L.TELEMETRY_HEADER);
  const dv = viewOf(b);
  const k = dv.getUint16(2, true);
  if (k > L.STATES_MAX)
    fail(ERR.bad_frame, `telemetry frame: nstates ${k}, more than ${L.STATES_MAX}`);
  const need = L.TELEMETRY_HEADER + 4 * k;
  if (b.length !== need)
    fail(ERR.bad_frame, `telemetry frame: ${b.length} bytes, but nstates ${k} needs ${need}`);
  const belief = [];
  for (let i = 0; i < k; i++) belief.push(dv.getFloat32(L.TELEMETRY_HEADER + 4 * i, true));
  const t = {
    type: 'telemetry', flags: b[1], avatar: dv.getUint32(4, true),
    time: getTime(dv, 8, 'telemetry', 'time'), pitch: dv.getFloat32(16, true),
    intensity: dv.getFloat32(20, true), belief,
  };
  checkTelemetry(t);
  return t;
}

// ==== Any frame ====

const DECODERS = {
  [FRAME.AUDIO]: decodeAudio, [FRAME.EVENTS]: decodeEvents,
  [FRAME.RELAY]: decodeRelay, [FRAME.TELEMETRY]: decodeTelemetry,
};
const ENCODERS = {
  audio: encodeAudio, events: (f) => encodeEvents(f.events), relay: encodeRelay,
  telemetry: encodeTelemetry,
};

/** Decodes any frame `dir` may receive into {type: 'audio'|'events'|'relay'|'telemetry', ...}. */
export function decodeFrame(data, dir = 'any') {
  return DECODERS[frameType(data, dir)](data);
}

/** Encodes a frame in decodeFrame's form. */
export function encodeFrame(frame) {
  const enc = ENCODERS[frame.type];
  if (!enc) fail(ERR.unknown_type, `binary frame: type "${frame.type}" is unknown`);
  return enc(frame);
}

// ==== JSON messages: reading fields ====

const IDENT = /^[A-Za-z0-9_.-]{1,64}$/;
const CONTROL = /[\x00-\x1f\x7f]/;

function utf8Length(s) {
  let n = 0;
  for (let i = 0; i < s.length; i++) {
    const c = s.charCodeAt(i);
    if (c < 0x80) n += 1;
    else if (c < 0x800) n += 2;
    else if (c >= 0xd800 && c <= 0xdbff && i + 1 < s.length &&
             (s.charCodeAt(i + 1) & 0xfc00) === 0xdc00) { n += 4; i++; }
    else n += 3;
  }
  return n;
}

const isObject = (v) => typeof v === 'object' && v !== null && !Array.isArray(v);

// Where a field is read: the message type and the path of its object.
class Reader {
  constructor(type, obj, pfx = '') { this.type = type; this.obj = obj; this.pfx = pfx; }
  bad(key, what) { fail(ERR.bad_message, `${this.type}: field '${this.pfx}${key}' ${what}`); }
  raw(key) { const v = Object.hasOwn(this.obj, key) ? this.obj[key] : undefined; return v ?? undefined; }
  present(key, required) {
    const v = this.raw(key);
    if (v === undefined && required) this.bad(key, 'is missing');
    return v;
  }
  checkStr(key, v, kind, max) {
    if (typeof v !== 'string') this.bad(key, 'must be a string');
    if (kind === 'ident' && !IDENT.test(v))
      this.bad(key, `must be 1 to ${L.NAME_MAX} characters of A-Z a-z 0-9 _ . -`);
    if ((kind === 'label' || kind === 'text') &&
        (CONTROL.test(v) || v.length === 0 || utf8Length(v) > max))
      this.bad(key, `must be 1 to ${max} bytes without control characters`);
    if (kind === 'any' && utf8Length(v) > max) this.bad(key, `must be at most ${max} bytes`);
    return v;
  }
  checkUint(key, v, min, max) {
    if (typeof v !== 'number' || !Number.isInteger(v) || v < min || v > max)
      this.bad(key, `must be an integer from ${min} to ${max}`);
    return v;
  }
  checkNum(key, v, min, max, openMin) {
    if (typeof v !== 'number' || !(v >= min && v <= max) || (openMin && v === min))
      this.bad(key, `must be a number ${openMin ? '>' : '>='} ${min} and <= ${max}`);
    return v;
  }
  str(key, required, kind, max = L.NAME_MAX) {
    const v = this.present(key, required);
    return v === undefined ? undefined : this.checkStr(key, v, kind, max);
  }
  uint(key, required, min, max) {
    const v = this.present(key, required);
    return v === undefined ? undefined : this.checkUint(key, v, min, max);
  }
  u32(key, required = true) { return this.uint(key, required, 0, 0xffffffff); }
  time(key) { return this.uint(key, true, 0, L.TIME_MAX); }
  num(key, min, max, openMin = false) {
    return this.checkNum(key, this.present(key, true), min, max, openMin);
  }
  bool(key, required) {
    const v = this.present(key, required);
    if (v !== undefined && typeof v !== 'boolean') this.bad(key, 'must be true or false');
    return v;
  }
  role(key) {
    const v = this.str(key, true, 'any');
    if (v !== 'speaker' && v !== 'listener' && v !== 'both' && v !== 'gateway')
      this.bad(key, 'must be "speaker", "listener", "both" or "gateway"');
    return v;
  }
  object(key) {
    const v = this.present(key, true);
    if (!isObject(v)) this.bad(key, 'must be an object');
    return new Reader(this.type, v, `${this.pfx}${key}.`);
  }
  array(key, required, max) {
    const v = this.present(key, required);
    if (v !== undefined && (!Array.isArray(v) || v.length > max))
      this.bad(key, `must be an array of at most ${max} entries`);
    return v;
  }
}

// Drops the undefined values of optional fields, keeping the order.
const compact = (o) => Object.fromEntries(Object.entries(o).filter(([, v]) => v !== undefined));
const speaks = (role) => role === 'speaker' || role === 'both';
const DBL_MAX = Number.MAX_VALUE;

// ==== JSON messages: client → server ====

function hello(r) {
  const room = r.str('room', true, 'ident'), role = r.role('role');
  const avatar = r.str('avatar', false, 'label');
  if (avatar === undefined && speaks(role))
    r.bad('avatar', `is missing (a ${role} speaks for an avatar)`);
  const token = r.str('token', false, 'text', L.TOKEN_MAX);
  const client = r.str('client', false, 'label', L.CLIENT_MAX);
  const telemetry = r.bool('telemetry', false) ? true : undefined;
  const batch = r.bool('batch', false) ? true : undefined;
  return compact({ type: 'hello', room, role, avatar, token, client, telemetry, batch });
}

function style(r) {
  const w = r.object('weights');
  const keys = Object.keys(w.obj);
  if (keys.length > L.STYLES_MAX)
    r.bad('weights', `has ${keys.length} tones, more than ${L.STYLES_MAX}`);
  const weights = keys.map((k) => {
    if (!IDENT.test(k))
      r.bad('weights', `has a tone name that is not 1 to ${L.NAME_MAX} characters of A-Z a-z 0-9 _ . -`);
    return [k, w.checkNum(k, w.raw(k), 0, 1, false)];
  });
  // ssrc: a gateway's stream; id: optional, echoed by the error that answers this request
  return compact({ type: 'style', weights: Object.fromEntries(weights), ssrc: r.u32('ssrc', false),
    id: r.str('id', false, 'label') });
}

const gesture = (r) => compact({ type: 'gesture', name: r.str('name', true, 'ident'),
  ssrc: r.u32('ssrc', false), id: r.str('id', false, 'label') });

// A declare's source: "host:port" or "[IPv6]:port", port 1..65535 (av_proto_msg.c).
const SOURCE = /^(\[[^\]]+\]|[^:\[\]]+):([0-9]{1,5})$/;

function declare(r) {
  const d = { type: 'declare', ssrc: r.u32('ssrc'), room: r.str('room', false, 'ident'),
    avatar: r.str('avatar', true, 'label'), payload_type: r.uint('payload_type', true, 0, 127),
    source: r.str('source', true, 'text', L.SOURCE_MAX), id: r.str('id', false, 'label') };
  const m = SOURCE.exec(d.source);
  if (!m || +m[2] < 1 || +m[2] > 65535 || m[1] === '[]')
    r.bad('source', 'must be "host:port" ("[IPv6]:port"), port 1 to 65535');
  return compact(d);
}

const undeclare = (r) => compact({ type: 'undeclare', ssrc: r.u32('ssrc'), id: r.str('id', false, 'label') });
const declared = (r) => compact({ type: 'declared', ssrc: r.u32('ssrc'), avatar_id: r.u32('avatar_id'),
  avatar: r.str('avatar', true, 'label'), room: r.str('room', true, 'ident'), id: r.str('id', false, 'label') });
const ping = (r) => ({ type: 'ping', client_time: r.num('client_time', -DBL_MAX, DBL_MAX) });

// ==== JSON messages: server → client ====

function avatar(r) {
  const a = { id: r.u32('id'), name: r.str('name', true, 'label'), speaking: r.bool('speaking', true) };
  if (r.raw('segment') === undefined && r.raw('frame') === undefined &&
      r.raw('start_time') === undefined) return a;
  return { ...a, segment: r.u32('segment'), frame: r.u32('frame'), start_time: r.time('start_time') };
}

function names(r, key, kind) {
  const list = r.array(key, false, L.LIST_MAX) ?? [];
  return list.map((v, i) => r.checkStr(`${key}[${i}]`, v, kind, L.NAME_MAX));
}

function room(r) {
  const q = r.object('room');
  const name = q.str('name', true, 'ident');
  const list = q.array('avatars', true, L.ROOM_AVATARS_MAX);
  const avatars = list.map((e, i) => {
    if (!isObject(e)) q.bad(`avatars[${i}]`, 'must be an object');
    return avatar(new Reader(r.type, e, `room.avatars[${i}].`));
  });
  return { name, avatars };
}

function library(r) {
  const q = r.object('library');
  return {
    name: q.str('name', true, 'label'), url: q.str('url', true, 'text', L.TEXT_MAX),
    hash: q.str('hash', true, 'text', L.TEXT_MAX), fps: q.num('fps', 0, 1000, true),
    segments: q.u32('segments'),
  };
}

function welcome(r) {
  const w = {
    type: 'welcome', session: r.str('session', true, 'label'), server_time: r.time('server_time'),
    lookahead_us: r.uint('lookahead_us', true, 0, L.DELAY_MAX),
    playout_delay_us: r.uint('playout_delay_us', true, 0, L.DELAY_MAX),
    max_message_bytes: r.uint('max_message_bytes', true, L.MESSAGE_MIN, 0xffffffff), role: r.role('role'),
  };
  const id = r.u32('avatar_id', false);
  if (id === undefined && speaks(w.role))
    r.bad('avatar_id', `is missing (role ${w.role} has an avatar)`);
  if (id !== undefined) w.avatar_id = id;
  w.relay = r.bool('relay', true);
  w.room = room(r);
  w.library = library(r);
  w.styles = names(r, 'styles', 'ident');
  w.gestures = names(r, 'gestures', 'ident');
  w.keywords = names(r, 'keywords', 'label');
  return w;
}

const joined = (r) => ({ type: 'joined', avatar: avatar(r.object('avatar')) });
const left = (r) => ({ type: 'left', avatar: r.u32('avatar') });
const speaking = (r) => ({
  type: 'speaking', avatar: r.u32('avatar'), speaking: r.bool('speaking', true), time: r.time('time'),
});

function keyword(r) {
  const k = { type: 'keyword', avatar: r.u32('avatar'), word: r.str('word', true, 'label'),
    time: r.time('time'), end_time: r.time('end_time') };
  if (k.end_time < k.time) r.bad('end_time', 'must not be before time');
  return k;
}

const pong = (r) => ({
  type: 'pong', client_time: r.num('client_time', -DBL_MAX, DBL_MAX), server_time: r.time('server_time'),
});

function error(r) {
  const e = { type: 'error', code: r.uint('code', true, 1, 65535), name: r.str('name', true, 'ident'),
    message: r.str('message', true, 'any', L.TEXT_MAX), fatal: r.bool('fatal', true),
    id: r.str('id', false, 'label'), seq: r.u32('seq', false) }; // the request it answers
  const known = codeName(e.code);
  if (known && known !== e.name) r.bad('name', `is "${e.name}" but code ${e.code} is "${known}"`);
  return compact(e);
}

const MESSAGES = {
  hello: ['to_server', hello], style: ['to_server', style], gesture: ['to_server', gesture],
  ping: ['to_server', ping], welcome: ['to_client', welcome], joined: ['to_client', joined],
  left: ['to_client', left], speaking: ['to_client', speaking], keyword: ['to_client', keyword],
  pong: ['to_client', pong], error: ['to_client', error],
  declare: ['to_server', declare], undeclare: ['to_server', undeclare], declared: ['to_client', declared],
};

// ==== JSON messages: the entry points ====

/**
 * Checks a message object meant for `dir` ('to_server', 'to_client' or
 * 'any') and returns its canonical form; throws a ProtocolError.
 */
export function validateMessage(obj, dir = 'any') {
  if (!isObject(obj)) fail(ERR.bad_message, 'message: not a JSON object');
  const type = new Reader('message', obj).str('type', true, 'any');
  const kind = Object.hasOwn(MESSAGES, type) ? MESSAGES[type] : undefined;
  if (!kind || (dir !== 'any' && kind[0] !== dir)) {
    const who = dir === 'to_server' ? 'server' : dir === 'to_client' ? 'client' : 'protocol';
    fail(ERR.unknown_type, `message: type "${type}" is unknown to the ${who}`);
  }
  return kind[1](new Reader(type, obj));
}

function parseJson(text) {
  try {
    return JSON.parse(text);
  } catch (e) {
    fail(ERR.bad_message, `message: not JSON: ${e.message}`);
  }
}

/** Parses and checks a text frame; returns the canonical message. */
export function parseMessage(text, dir = 'any') {
  return validateMessage(parseJson(text), dir);
}

/** The most messages one batch frame holds (PROTOCOL.md, JSON rules). */
export const BATCH_MAX = 1024;

/**
 * Parses a text frame as a client that said `batch` in its hello gets it:
 * one message or an array of them. Returns the canonical messages in order;
 * a bad element fails the whole frame, naming the element.
 */
export function parseMessages(text, dir = 'any') {
  const obj = parseJson(text);
  if (!Array.isArray(obj)) return [validateMessage(obj, dir)];
  if (obj.length < 1 || obj.length > BATCH_MAX)
    fail(ERR.bad_message, `message batch: holds ${obj.length} messages (1 to ${BATCH_MAX})`);
  return obj.map((m, i) => {
    try {
      return validateMessage(m, dir);
    } catch (e) {
      if (e instanceof ProtocolError) fail(e.code, `message batch, element ${i}: ${e.message}`);
      throw e;
    }
  });
}

/** The text frame of a message (checked first, as the peer will). */
export function buildMessage(obj) {
  return JSON.stringify(validateMessage(obj));
}

// Shorthands for the messages a client sends.
export const helloMessage = (fields) => buildMessage({ type: 'hello', ...fields });
/** id (optional): the request's id, echoed by an error that answers it. */
export const styleMessage = (weights, id) => buildMessage(compact({ type: 'style', weights, id }));
export const gestureMessage = (name, id) => buildMessage(compact({ type: 'gesture', name, id }));
export const pingMessage = (clientTime) => buildMessage({ type: 'ping', client_time: clientTime });
