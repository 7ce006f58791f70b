// clock.js: the daemon's clock seen from the browser (PROTOCOL.md, "Clock
// and timing"). Server times are µs; the local clock is performance.now().
// welcome.server_time gives a first estimate; each pong refines it, keeping
// the estimate of the ping with the smallest round trip of the last few.
export class ServerClock {
  constructor() { this.offset = null; this.samples = []; }
  local() { return performance.now() * 1000; }
  now() { return this.local() + (this.offset ?? 0); }
  synced() { return this.offset !== null; }
  fromWelcome(serverTime) { this.offset = serverTime - this.local(); this.samples = []; }
  fromPong(c0, serverTime) {
    const c1 = this.local();
    this.samples.push({ rtt: c1 - c0, offset: serverTime - (c0 + c1) / 2 });
    if (this.samples.length > 8) this.samples.shift();
    this.offset = this.samples.reduce((a, b) => (b.rtt < a.rtt ? b : a)).offset;
  }
  rtt() { return this.samples.length ? Math.min(...this.samples.map((s) => s.rtt)) : null; }
}
