// connection.js: one avatar.v1 session with the daemon, kept alive.
//
// Opens ws://<page host>/ with the subprotocol, sends hello, keeps the clock
// synchronised with pings, and reconnects with exponential backoff (0.5 s
// doubling to 30 s, with jitter) after the closes PROTOCOL.md ("Closing")
// says to retry; after the others it stops and says why.
import { SUBPROTOCOL, helloMessage, pingMessage, parseMessages, decodeFrame, codeName } from '../avatar-proto.js';
import { ServerClock } from './clock.js';

const RETRY = new Set([1001, 1006, 4008, 4016, 4017, 4023, 4024, 4025]);
const PING_MS = 2000;

export class Connection {
  constructor(handlers) {
    this.h = handlers; // {state(text, kind), message(msg), frame(f)}
    this.clock = new ServerClock();
    this.backoff = 500;
    this.ws = null;
    this.welcome = null;
  }

  url() {
    return `${location.protocol === 'https:' ? 'wss' : 'ws'}://${location.host}/`;
  }

  // hello fields: {room, role, avatar?, telemetry}
  open(hello) {
    this.hello = hello;
    this.close();
    this.wanted = true;
    this.connect();
  }

  connect() {
    clearTimeout(this.retryTimer);
    const ws = new WebSocket(this.url(), SUBPROTOCOL);
    ws.binaryType = 'arraybuffer';
    this.ws = ws;
    this.welcome = null;
    this.h.state('connecting…', 'wait');
    ws.onopen = () => {
      // batch: a busy room may join our waiting messages into one text frame
      ws.send(helloMessage({ client: 'avatar-web/0.1', batch: true, ...this.hello }));
      this.h.state('joining…', 'wait');
    };
    ws.onmessage = (e) => this.receive(e.data);
    ws.onclose = (e) => this.closed(ws, e);
    ws.onerror = () => {}; // onclose follows with the code
  }

  receive(data) {
    try {
      if (typeof data === 'string') {
        for (const msg of parseMessages(data, 'to_client')) this.message(msg);
      } else {
        this.h.frame(decodeFrame(data, 'to_client'));
      }
    } catch (e) {
      this.h.state(`protocol: ${e.message}`, 'warn');
    }
  }

  message(msg) {
    if (msg.type === 'welcome') {
      this.welcome = msg;
      this.backoff = 500;
      this.clock.fromWelcome(msg.server_time);
      clearInterval(this.pinger); // a second welcome: the room's library changed
      this.pinger = setInterval(() => this.ping(), PING_MS);
      this.ping();
      this.h.state(`joined ${msg.room.name} as ${msg.role}`, 'ok');
    } else if (msg.type === 'pong') {
      this.clock.fromPong(msg.client_time, msg.server_time);
    }
    this.h.message(msg);
  }

  ping() {
    if (this.ws?.readyState === WebSocket.OPEN) this.ws.send(pingMessage(this.clock.local()));
  }

  closed(ws, e) {
    if (ws !== this.ws) return;
    clearInterval(this.pinger);
    this.ws = null;
    this.welcome = null;
    this.h.message({ type: 'closed' });
    if (!this.wanted) return;
    const why = e.code >= 4000 ? codeName(e.code - 4000) ?? e.reason : `code ${e.code}`;
    if (RETRY.has(e.code) || e.code === 1005) {
      const wait = this.backoff * (0.75 + Math.random() / 2);
      this.backoff = Math.min(this.backoff * 2, 30000);
      this.h.state(`disconnected (${why}); retrying in ${(wait / 1000).toFixed(1)} s`, 'warn');
      this.retryTimer = setTimeout(() => this.connect(), wait);
    } else {
      this.h.state(`closed: ${why}${e.reason && e.reason !== why ? ` (${e.reason})` : ''}`, 'err');
    }
  }

  send(data) {
    if (this.welcome && this.ws?.readyState === WebSocket.OPEN) this.ws.send(data);
  }

  close() {
    this.wanted = false;
    clearTimeout(this.retryTimer);
    clearInterval(this.pinger);
    if (this.ws) {
      const ws = this.ws;
      this.ws = null;
      ws.close(1000);
    }
  }
}
