// test_proto.mjs: the JS twin of the avatar.v1 codec (proto/avatar-proto.js)
// against the shared test vectors (proto/vectors/vectors.json), the same the
// C codec passes; plus inputs at an offset inside a larger buffer, and
// truncated or random frames, which must fail with a ProtocolError (never a
// RangeError from reading past the end). Run: node --test tests/js/test_proto.mjs
// Tokens are minted and checked by the daemon and the world's backend, not by
// browsers, so the token cases are the C test's alone.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';
import * as P from '../../proto/avatar-proto.js';

const vectors = JSON.parse(
  readFileSync(new URL('../../proto/vectors/vectors.json', import.meta.url), 'utf8'));
const cases = (kind) => vectors.cases.filter((c) => c.kind === kind);

const hex = (b) => Buffer.from(b.buffer, b.byteOffset, b.byteLength).toString('hex');
const unhex = (h) => new Uint8Array(Buffer.from(h, 'hex'));

// A decoded frame in the vectors' form (Opus packets as hex), and back.
const plain = (f) => ('opus' in f ? { ...f, opus: hex(f.opus) } : f);
const unplain = (d) => ('opus' in d ? { ...d, opus: unhex(d.opus) } : d);

function assertProtocolError(fn, c) {
  assert.throws(fn, (e) => {
    assert.ok(e instanceof P.ProtocolError, `${c.name}: ${e}`);
    assert.equal(e.codeName, c.error, `${c.name}: ${e.message}`);
    assert.equal(e.code, P.ERR[c.error]);
    if (c.mentions) assert.ok(e.message.includes(c.mentions), `${c.name}: '${e.message}' lacks '${c.mentions}'`);
    return true;
  });
}

test('the error table is the protocol\'s', () => {
  assert.deepEqual(P.ERRORS.map((e) => ({ ...e })), vectors.errors);
  for (const e of vectors.errors) {
    assert.equal(P.codeName(e.code), e.name);
    assert.equal(P.codeFatal(e.code), e.fatal);
  }
  assert.equal(P.codeName(0), undefined);
  assert.equal(P.codeFatal(999), true);
});

test('binary vectors', async (t) => {
  for (const c of cases('binary')) {
    await t.test(c.name, () => {
      const bytes = unhex(c.hex);
      const dir = c.dir ?? 'any';
      if (!c.decoded) {
        assertProtocolError(() => P.decodeFrame(bytes, dir), c);
        return;
      }
      const got = P.decodeFrame(bytes, dir);
      assert.deepEqual(plain(got), c.decoded);
      // the same bytes inside a larger buffer, as a view, an ArrayBuffer and a DataView
      const big = new Uint8Array(bytes.length + 7);
      big.set(bytes, 3);
      const view = big.subarray(3, 3 + bytes.length);
      assert.deepEqual(plain(P.decodeFrame(view, dir)), c.decoded);
      assert.deepEqual(plain(P.decodeFrame(bytes.slice().buffer, dir)), c.decoded);
      assert.deepEqual(plain(P.decodeFrame(new DataView(big.buffer, 3, bytes.length), dir)), c.decoded);
      if (!c.decode_only) assert.equal(hex(P.encodeFrame(unplain(c.decoded))), c.hex);
    });
  }
});

test('json vectors', async (t) => {
  for (const c of cases('json')) {
    await t.test(c.name, () => {
      const dir = c.dir ?? 'any';
      if (!c.decoded) {
        assertProtocolError(() => P.parseMessage(c.text, dir), c);
        return;
      }
      const got = P.parseMessage(c.text, dir);
      assert.deepEqual(got, c.decoded);
      const built = P.buildMessage(got);
      assert.deepEqual(P.parseMessage(built), c.decoded, 'the built text parses back');
      assert.deepEqual(P.validateMessage(c.decoded), c.decoded, 'canonical is a fixed point');
    });
  }
});

test('batch vectors', async (t) => {
  for (const c of cases('batch')) {
    await t.test(c.name, () => {
      if (!c.decoded) {
        assertProtocolError(() => P.parseMessages(c.text, c.dir), c);
        return;
      }
      assert.deepEqual(P.parseMessages(c.text, c.dir), c.decoded);
    });
  }
});

test('the vectors hold only known kinds, and enough of each', () => {
  const kinds = new Set(vectors.cases.map((c) => c.kind));
  assert.deepEqual([...kinds].sort(), ['batch', 'binary', 'json', 'token']);
  assert.ok(cases('batch').length >= 6);
  assert.ok(cases('binary').length >= 20 && cases('json').length >= 20);
});

test('every truncation of a fixed-size frame fails cleanly', () => {
  const frames = [
    P.encodeEvents([{ avatar: 1, segment: 2, frame: 3, audio_seq: 4, start_time: 2 ** 40, flags: 1 },
      { avatar: 5, segment: 6, frame: 7, audio_seq: 0, start_time: 0, flags: 0 }]),
    P.encodeTelemetry({ avatar: 1, time: 5, pitch: 100, intensity: -20, belief: [0.5, 0.5] }),
  ];
  for (const f of frames)
    for (let k = 0; k < f.length; k++)
      assert.throws(() => P.decodeFrame(f.subarray(0, k)), P.ProtocolError, `prefix ${k}`);
});

test('random and mutated frames are rejected with bad_frame/unknown_type or re-encode exactly', () => {
  let seed = 0x2545f491;
  const rand = () => { seed ^= seed << 13; seed ^= seed >>> 17; seed ^= seed << 5; return seed >>> 0; };
  const types = [0x01, 0x81, 0x82, 0x83];
  const pkt = new Uint8Array(20);
  pkt[0] = 0x48;
  const seeds = [
    P.encodeAudio({ duration: 960, seq: 7, opus: pkt }),
    P.encodeRelay({ duration: 960, avatar: 3, time: 123456, seq: 7, opus: pkt }),
    P.encodeTelemetry({ avatar: 1, time: 9, pitch: 100, intensity: 0, belief: [0.25, 0.25, 0.5] }),
    P.encodeEvents([{ avatar: 1, segment: 2, frame: 3, audio_seq: 4, start_time: 5, flags: 1 }]),
  ];
  let accepted = 0;
  for (let round = 0; round < 40000; round++) {
    let b;
    if (round % 2) {
      b = new Uint8Array(rand() % 64);
      for (let i = 0; i < b.length; i++) b[i] = rand() & 0xff;
      if (b.length && rand() % 5) b[0] = types[rand() % 4];
    } else {
      const s = seeds[rand() % 4];
      b = new Uint8Array(rand() % 4 === 0 ? rand() % (s.length + 8) : s.length);
      b.set(s.subarray(0, Math.min(b.length, s.length)));
      for (let k = rand() % 3 + 1; k > 0 && b.length; k--) b[rand() % b.length] = rand() & 0xff;
    }
    let f;
    try {
      f = P.decodeFrame(b);
    } catch (e) {
      assert.ok(e instanceof P.ProtocolError, `round ${round}: ${e}`);
      assert.ok(e.code === P.ERR.bad_frame || e.code === P.ERR.unknown_type);
      continue;
    }
    accepted++;
    if (f.type !== 'events') assert.equal(hex(P.encodeFrame(f)), hex(b)); // events: reserved bytes
  }
  assert.ok(accepted > 1000 && accepted < 40000, `${accepted} accepted`);
});

test('encoders refuse what the decoders would reject', () => {
  const opus = new Uint8Array([0x48, 1, 2]);
  assert.equal(P.encodeAudio({ duration: 960, seq: 1, opus }).length, 11);
  assert.throws(() => P.encodeAudio({ duration: 480, seq: 1, opus }), /TOC/);
  assert.throws(() => P.encodeAudio({ duration: 960, seq: -1, opus }), /seq/);
  assert.throws(() => P.encodeAudio({ duration: 960, seq: 2 ** 32, opus }), /seq/);
  assert.throws(() => P.encodeEvents([]), /count/);
  assert.throws(() => P.encodeEvents([{ avatar: 1, segment: 1, frame: 0, start_time: 2 ** 53 }]), /start_time/);
  assert.throws(() => P.encodeTelemetry({ avatar: 1, time: 0, pitch: 1, intensity: 0, belief: [2] }), /belief\[0\]/);
  assert.throws(() => P.buildMessage({ type: 'hello', role: 'listener' }), /'room'/);
  assert.throws(() => P.styleMessage({ happy: 2 }), /'weights.happy'/);
  assert.equal(P.pingMessage(5), '{"type":"ping","client_time":5}');
  assert.equal(P.gestureMessage('wave'), '{"type":"gesture","name":"wave"}');
  assert.deepEqual(JSON.parse(P.helloMessage({ room: 'lobby', role: 'listener', extra: 1 })),
    { type: 'hello', room: 'lobby', role: 'listener' });
});

test('u64 times round-trip above 2^32 without BigInt', () => {
  for (const t of [0, 1, 2 ** 32 - 1, 2 ** 32, 2 ** 32 + 1, 123456789012345, P.LIMITS.TIME_MAX]) {
    const f = P.decodeRelay(P.encodeRelay({ duration: 0, flags: 1, avatar: 1, time: t, seq: 0, opus: new Uint8Array(0) }));
    assert.equal(f.time, t);
  }
});
