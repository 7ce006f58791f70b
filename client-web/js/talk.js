// talk.js: the microphone to Opus packets (PROTOCOL.md, "Audio").
//
// getUserMedia -> an AudioContext at 48 kHz -> an AudioWorklet that hands
// the samples over -> WebCodecs AudioEncoder (Opus, mono, 24 kb/s, 20 ms
// frames) -> one audio frame per packet, with a session-wide sequence number;
// on release the encoder is flushed and a bare END_OF_TALK marker follows.
import { encodeAudio, AUDIO_END_OF_TALK } from '../avatar-proto.js';

const RATE = 48000;

// Why talking cannot work here, or null.
export function talkUnsupported() {
  if (!window.isSecureContext)
    return 'talking needs a secure page (https, or http://localhost / 127.0.0.1)';
  if (typeof AudioEncoder === 'undefined')
    return 'this browser has no WebCodecs AudioEncoder: talking is not possible (try Chromium or Chrome)';
  if (!navigator.mediaDevices?.getUserMedia) return 'this browser cannot capture the microphone';
  return null;
}

export class Talker {
  constructor(send) {
    this.send = send; // (Uint8Array) => void
    this.seq = (Math.random() * 2 ** 32) >>> 0;
    this.active = false;
    this.sent = 0;
  }

  async start() {
    const why = talkUnsupported();
    if (why) throw new Error(why);
    const sup = await AudioEncoder.isConfigSupported(this.config());
    if (!sup.supported) throw new Error('this browser cannot encode Opus with WebCodecs');
    try {
      this.stream = await navigator.mediaDevices.getUserMedia({
        audio: { channelCount: 1, echoCancellation: true, noiseSuppression: true } });
    } catch (e) {
      throw new Error(e.name === 'NotAllowedError'
        ? 'the microphone was denied: allow it in the browser to talk'
        : `no microphone: ${e.message}`);
    }
    this.ctx = new AudioContext({ sampleRate: RATE });
    await this.ctx.audioWorklet.addModule(new URL('./capture-worklet.js', import.meta.url));
    this.node = new AudioWorkletNode(this.ctx, 'avatar-capture');
    this.source = this.ctx.createMediaStreamSource(this.stream);
    this.source.connect(this.node);
    this.encoder = new AudioEncoder({
      output: (chunk) => this.packet(chunk),
      error: (e) => console.warn('encoder:', e.message),
    });
    this.encoder.configure(this.config());
    this.samples = 0;
    this.active = true;
    this.node.port.onmessage = (m) => this.feed(m.data);
  }

  config() {
    return { codec: 'opus', sampleRate: RATE, numberOfChannels: 1, bitrate: 24000,
      opus: { frameDuration: 20000 } };
  }

  feed(pcm) {
    if (!this.active || this.encoder.state !== 'configured') return;
    const data = new AudioData({ format: 'f32-planar', sampleRate: RATE, numberOfFrames: pcm.length,
      numberOfChannels: 1, timestamp: Math.round(this.samples * 1e6 / RATE), data: pcm });
    this.samples += pcm.length;
    this.encoder.encode(data);
    data.close();
  }

  packet(chunk) {
    const opus = new Uint8Array(chunk.byteLength);
    chunk.copyTo(opus);
    const duration = Math.round((chunk.duration ?? 20000) * RATE / 1e6);
    this.send(encodeAudio({ flags: 0, duration, seq: this.nextSeq(), opus }));
    this.sent++;
  }

  nextSeq() { const s = this.seq; this.seq = (this.seq + 1) >>> 0; return s; }

  // Stops capture first, then flushes what the encoder holds (bounded: a
  // stuck flush must not keep the spurt open), then marks the end of talk.
  async stop() {
    if (!this.active) return;
    this.active = false;
    this.node.port.onmessage = null;
    this.source.disconnect();
    this.stream.getTracks().forEach((t) => t.stop());
    const flushed = this.encoder.flush().catch(() => {});
    await Promise.race([flushed, new Promise((r) => setTimeout(r, 300))]);
    this.send(encodeAudio({ flags: AUDIO_END_OF_TALK, duration: 0, seq: this.nextSeq(), opus: new Uint8Array(0) }));
    this.ended = true;
    if (this.encoder.state !== 'closed') this.encoder.close();
    this.ctx.close().catch(() => {});
  }
}
