// capture-worklet.js: the microphone's samples, off the audio thread, to
// talk.js (mono: the first channel), in the AudioContext's sample rate.
class Capture extends AudioWorkletProcessor {
  process(inputs) {
    const ch = inputs[0]?.[0];
    if (ch) this.port.postMessage(ch.slice(0));
    return true;
  }
}
registerProcessor('avatar-capture', Capture);
