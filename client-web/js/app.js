// app.js: the page: the session, the room's avatars and the controls.
//
// Joins as a listener (with telemetry) for the room and name in the fields;
// pressing Talk rejoins as `both` so the user's own avatar appears and the
// microphone drives it. Every avatar of the room is a figure on the stage
// (figures.js), a label with a speaking dot, and a row in the side panel with
// mute, pitch, intensity and the controller's belief over hidden states.
// window.avatarClient exposes the state for the browser tests.
import { gestureMessage, styleMessage } from '../avatar-proto.js';
import { Connection } from './connection.js';
import { loadLibrary } from './library.js';
import { Stage } from './figures.js';
import { Coupling } from './coupling.js';
import { Talker, talkUnsupported } from './talk.js';
import { Hearer } from './hear.js';

const $ = (id) => document.getElementById(id);
const params = new URLSearchParams(location.search);
const ui = {
  room: $('room'), name: $('name'), join: $('join'), talk: $('talk'), sound: $('sound'),
  state: $('state'), note: $('note'), panel: $('avatars'), labels: $('labels'),
  styles: $('styles'), gestures: $('gestures'),
};
ui.room.value = params.get('room') || 'lobby';
ui.name.value = params.get('name') || `guest-${Math.floor(Math.random() * 9000 + 1000)}`;

const stage = new Stage($('stage'));
const avatars = new Map(); // id -> {id, name, speaking, fig, row, label, pending: []}
const stats = { events: 0, telemetry: 0, relay: 0 };
let library = null;
let role = 'listener';
let talker = null;

const conn = new Connection({
  state: (text, kind) => { ui.state.textContent = text; ui.state.className = kind; },
  message: onMessage,
  frame: onFrame,
});
const hearer = new Hearer(conn.clock);

function note(text) { ui.note.textContent = text || ''; ui.note.hidden = !text; }

function join(asRole) {
  role = asRole;
  conn.open({ room: ui.room.value.trim(), role, avatar: role === 'listener' ? undefined : ui.name.value.trim(),
    telemetry: true });
}

// ==== Messages ====

function onMessage(msg) {
  switch (msg.type) {
  case 'welcome': return onWelcome(msg);
  case 'joined': return addAvatar(msg.avatar);
  case 'left': return removeAvatar(msg.avatar);
  case 'speaking': {
    const a = avatars.get(msg.avatar);
    if (a) { a.speaking = msg.speaking; showSpeaking(a); }
    return;
  }
  case 'keyword': return showKeyword(msg);
  case 'error': return note(`server: ${msg.name}: ${msg.message}`);
  case 'closed': return clearAvatars();
  default:
  }
}

async function onWelcome(w) {
  hearer.delay = w.playout_delay_us;
  clearAvatars();
  for (const a of w.room.avatars) addAvatar(a);
  controls(w);
  try {
    library = await loadLibrary(w.library, (n, of) => { ui.state.textContent = `loading library ${n}/${of}`; });
  } catch (e) {
    note(`could not load the motion library: ${e.message}`);
    return;
  }
  if (conn.welcome !== w) return; // reconnected meanwhile
  ui.state.textContent = `joined ${w.room.name} as ${w.role} · ${library.clips.length} clips`;
  for (const a of avatars.values()) dress(a);
}

function addAvatar(info) {
  const a = { id: info.id, name: info.name, speaking: info.speaking, pending: [] };
  if (info.start_time !== undefined)
    a.pending.push({ segment: info.segment, frame: info.frame, start: info.start_time });
  avatars.set(a.id, a);
  a.row = panelRow(a);
  a.coupling = new Coupling();
  a.label = document.createElement('div');
  a.label.className = 'label';
  a.label.textContent = a.name;
  a.caption = document.createElement('div');
  a.caption.className = 'caption';
  a.caption.hidden = true;
  a.label.append(a.caption);
  ui.labels.append(a.label);
  showSpeaking(a);
  if (library) dress(a);
}

function dress(a) {
  if (a.fig) return;
  a.fig = stage.add(a.id, a.name, library);
  for (const ev of a.pending) a.fig.push(ev);
  a.pending = [];
}

function removeAvatar(id) {
  const a = avatars.get(id);
  if (!a) return;
  stage.remove(id);
  hearer.remove(id);
  a.row.remove();
  a.label.remove();
  clearTimeout(a.captionTimer);
  avatars.delete(id);
}

function clearAvatars() { for (const id of [...avatars.keys()]) removeAvatar(id); }

// A spotted keyword (issue 10): the word under the avatar's name, briefly.
const CAPTION_MS = 2000;
function showKeyword(k) {
  const a = avatars.get(k.avatar);
  if (!a) return;
  a.caption.textContent = k.word;
  a.caption.hidden = false;
  clearTimeout(a.captionTimer);
  a.captionTimer = setTimeout(() => { a.caption.hidden = true; }, CAPTION_MS);
}

function showSpeaking(a) {
  a.row.classList.toggle('speaking', !!a.speaking);
  a.label.classList.toggle('speaking', !!a.speaking);
}

// ==== Frames ====

function onFrame(f) {
  if (f.type === 'events') {
    for (const e of f.events) {
      const a = avatars.get(e.avatar);
      if (!a) continue;
      stats.events++;
      const ev = { segment: e.segment, frame: e.frame, start: e.start_time };
      if (a.fig) a.fig.push(ev); else a.pending.push(ev);
    }
  } else if (f.type === 'relay') {
    stats.relay++;
    hearer.relay(f);
  } else if (f.type === 'telemetry') {
    stats.telemetry++;
    const a = avatars.get(f.avatar);
    if (a) showTelemetry(a, f);
  }
}

// ==== Side panel ====

function bar(cls, label) {
  const d = document.createElement('div');
  d.className = `bar ${cls}`;
  d.innerHTML = `<span class="k">${label}</span><span class="track"><span class="fill"></span></span><span class="v">—</span>`;
  return d;
}

function panelRow(a) {
  const row = document.createElement('div');
  row.className = 'avatar';
  row.dataset.id = a.id;
  const head = document.createElement('div');
  head.className = 'head';
  head.innerHTML = '<span class="dot"></span>';
  head.append(document.createTextNode(a.name));
  const mute = document.createElement('label');
  mute.className = 'mute';
  mute.innerHTML = '<input type="checkbox"> mute';
  mute.firstChild.onchange = (e) => hearer.setMuted(a.id, e.target.checked);
  head.append(mute);
  row.append(head, bar('pitch', 'pitch'), bar('intensity', 'level'));
  const belief = document.createElement('div');
  belief.className = 'belief';
  belief.title = 'belief over hidden states';
  row.append(belief);
  const plot = document.createElement('canvas');
  plot.className = 'coupling';
  plot.width = 236;
  plot.height = 48;
  plot.title = 'hand speed (blue) against speech level (orange), the last 10 s';
  const r = document.createElement('div');
  r.className = 'coupling-r';
  row.append(plot, r);
  ui.panel.append(row);
  return row;
}

// The last seconds of hand speed against speech level, each scaled to its
// own range, and their correlation (coupling.js).
function drawCoupling(a, now) {
  const canvas = a.row.querySelector('canvas.coupling'), ctx = canvas.getContext('2d');
  const g = a.coupling.grid(now / 1e6);
  ctx.clearRect(0, 0, canvas.width, canvas.height);
  const line = (v, color) => {
    const xs = v.filter((x) => x !== null);
    if (xs.length < 2) return;
    const lo = Math.min(...xs), hi = Math.max(...xs), span = hi - lo || 1;
    ctx.strokeStyle = color;
    ctx.beginPath();
    v.forEach((x, i) => {
      if (x === null) return;
      const px = (i / (v.length - 1)) * canvas.width, py = canvas.height - 2 - ((x - lo) / span) * (canvas.height - 4);
      ctx.lineTo(px, py);
    });
    ctx.stroke();
  };
  line(g.level, '#f59e0b');
  line(g.speed, '#3b82f6');
  const r = a.coupling.r(now / 1e6);
  a.row.querySelector('.coupling-r').textContent = r === null ? 'hands vs voice: —' : `hands vs voice: r ${r.toFixed(2)}`;
}

function setBar(el, frac, text) {
  el.querySelector('.fill').style.width = `${Math.max(0, Math.min(1, frac)) * 100}%`;
  el.querySelector('.v').textContent = text;
}

// Until an avatar has sent audio (telemetry VOICED or SPEAKING, bits 0-1) its
// level is unknown, not 0 dB: both bars say "—".
function showTelemetry(a, t) {
  a.heard ||= (t.flags & 3) !== 0;
  if (a.heard) a.coupling.addLevel(conn.clock.now() / 1e6, t.intensity);
  setBar(a.row.querySelector('.pitch'), t.pitch / 400, t.pitch > 0 ? `${t.pitch.toFixed(0)} Hz` : '—');
  setBar(a.row.querySelector('.intensity'), a.heard ? (t.intensity - 20) / 70 : 0,
    a.heard ? `${t.intensity.toFixed(0)} dB` : '—');
  const b = a.row.querySelector('.belief');
  while (b.children.length < t.belief.length) b.append(document.createElement('span'));
  t.belief.forEach((p, i) => { b.children[i].style.height = `${(p * 100).toFixed(0)}%`; });
}

// ==== Controls ====

function controls(w) {
  const speaker = w.role !== 'listener';
  ui.styles.replaceChildren();
  ui.gestures.replaceChildren();
  if (!speaker) return;
  const weights = {};
  for (const s of w.styles) {
    const l = document.createElement('label');
    l.innerHTML = `${s} <input type="range" min="0" max="1" step="0.05" value="0">`;
    l.lastChild.oninput = (e) => { weights[s] = Number(e.target.value); conn.send(styleMessage(weights)); };
    ui.styles.append(l);
  }
  for (const g of w.gestures) {
    const b = document.createElement('button');
    b.textContent = g;
    b.onclick = () => conn.send(gestureMessage(g));
    ui.gestures.append(b);
  }
}

ui.join.onclick = () => join(role);

ui.talk.onclick = async () => {
  if (talker?.active) {
    ui.talk.textContent = 'Talk';
    ui.talk.classList.remove('on');
    await talker.stop();
    return;
  }
  const why = talkUnsupported();
  if (why) return note(why);
  if (role === 'listener') join('both');
  talker = new Talker((data) => conn.send(data));
  try {
    await talker.start();
  } catch (e) {
    talker = null;
    return note(e.message);
  }
  note('');
  ui.talk.textContent = 'Stop talking';
  ui.talk.classList.add('on');
};

ui.sound.onclick = async () => {
  if (!hearer.supported()) return note('this browser has no WebCodecs AudioDecoder: voices cannot be played');
  await hearer.enable();
  ui.sound.disabled = true;
  ui.sound.textContent = 'Sound on';
};

// ==== Frame loop ====

function frame() {
  const now = conn.clock.now();
  stage.render(now);
  for (const a of avatars.values()) {
    const v = a.fig?.handSpeed(now);
    if (v !== null && v !== undefined) a.coupling.addSpeed(now / 1e6, v);
    if (now - (a.drawnAt ?? 0) > 100e3) { drawCoupling(a, now); a.drawnAt = now; }
    const p = a.fig && stage.screenPos(a.fig);
    a.label.hidden = !p;
    if (p) a.label.style.transform = `translate(${p.x}px, ${p.y}px) translate(-50%, -100%)`;
  }
  requestAnimationFrame(frame);
}

window.avatarClient = {
  state: () => ui.state.textContent,
  joined: () => !!conn.welcome,
  role: () => conn.welcome?.role ?? null,
  avatars: () => [...avatars.values()].map((a) => ({ id: a.id, name: a.name, speaking: !!a.speaking,
    figure: !!a.fig, transitions: a.fig?.transitions ?? 0, pose: a.fig?.poseSignature() ?? null,
    level: a.row.querySelector('.intensity .v').textContent,
    coupling: { speeds: a.coupling.speed.length, levels: a.coupling.level.length,
      r: a.coupling.r(conn.clock.now() / 1e6) } })),
  stats: () => ({ ...stats, sent: talker?.sent ?? 0, ended: !!talker?.ended, played: hearer.played }),
};

join('listener');
requestAnimationFrame(frame);
