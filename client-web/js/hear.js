// hear.js: the relayed voices, played on the server's clock.
//
// Each speaker gets a WebCodecs AudioDecoder; a relayed packet's `time` rides
// through the decoder as the chunk's timestamp, and the decoded samples are
// scheduled in Web Audio at time + playout_delay_us (PROTOCOL.md, "Voice
// relay"), which is when its gestures play too. Late audio is dropped rather
// than played out of sync. Mute is per avatar.
const RATE = 48000;

export class Hearer {
  constructor(clock) {
    this.clock = clock;
    this.voices = new Map(); // avatar -> {decoder, muted}
    this.delay = 0;
    this.played = 0;
  }

  supported() { return typeof AudioDecoder !== 'undefined'; }

  // Needs a user gesture on most browsers; called from the first click.
  enable() {
    if (!this.ctx) this.ctx = new AudioContext({ sampleRate: RATE });
    return this.ctx.resume();
  }

  setMuted(avatar, muted) { this.voice(avatar).muted = muted; }
  muted(avatar) { return this.voices.get(avatar)?.muted ?? false; }

  voice(avatar) {
    let v = this.voices.get(avatar);
    if (!v) {
      v = { muted: false, decoder: null };
      this.voices.set(avatar, v);
    }
    if (!v.decoder && this.supported()) {
      v.decoder = new AudioDecoder({ output: (d) => this.play(v, d), error: (e) => {
        console.warn('decoder:', e.message); v.decoder = null; } });
      v.decoder.configure({ codec: 'opus', sampleRate: RATE, numberOfChannels: 1 });
    }
    return v;
  }

  relay(r) {
    if (!this.ctx || r.duration === 0 || r.opus.length === 0) return;
    const v = this.voice(r.avatar);
    if (v.muted || !v.decoder) return;
    v.decoder.decode(new EncodedAudioChunk({ type: 'key', timestamp: r.time,
      duration: r.duration * 1e6 / RATE, data: r.opus }));
  }

  play(v, data) {
    const at = (data.timestamp + this.delay - this.clock.now()) / 1e6;
    if (v.muted || at < -0.005 || this.ctx.state !== 'running') { data.close(); return; }
    const buf = this.ctx.createBuffer(1, data.numberOfFrames, data.sampleRate);
    const pcm = new Float32Array(data.numberOfFrames);
    data.copyTo(pcm, { planeIndex: 0, format: 'f32-planar' });
    buf.copyToChannel(pcm, 0);
    data.close();
    const src = this.ctx.createBufferSource();
    src.buffer = buf;
    src.connect(this.ctx.destination);
    src.start(this.ctx.currentTime + Math.max(0, at));
    this.played++;
  }

  remove(avatar) {
    const v = this.voices.get(avatar);
    if (v?.decoder && v.decoder.state !== 'closed') v.decoder.close();
    this.voices.delete(avatar);
  }
}
