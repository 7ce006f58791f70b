// harness.mjs: what the browser tests share: the real daemon on a loopback
// port (its config written to the test's tmp folder, the port read from the
// line it prints), Debian's chromium driven by playwright-core, /metrics.
//
// Missing prerequisites skip (exit 77, which meson reports as skipped) unless
// CI=true, where they fail: the real speech (pocketsphinx-testdata, joined
// into the build by tests/speech/make_speech.py), the npm packages (`npm ci`
// in tests/browser and client-web, done by setup.sh) and chromium. Every
// process a test starts here is killed when the test's process exits, however
// it exits (a skip, a failed assertion), so none is left holding meson's pipe.
import { spawn } from 'node:child_process';
import { existsSync, mkdirSync, rmSync, statSync, writeFileSync } from 'node:fs';
import { join } from 'node:path';

const env = process.env;
export const SOURCE = env.AVATAR_SOURCE_ROOT;
export const TMP = join(env.AVATAR_TEST_TMP || '/tmp', 'browser');
export const CHROMIUM = '/usr/bin/chromium';
mkdirSync(TMP, { recursive: true });

export function skipOrFail(why) {
  if (env.CI === 'true') {
    console.error(`FAIL: ${why}, and CI=true requires it`);
    process.exit(1);
  }
  console.log(`SKIP: ${why}`);
  process.exit(77);
}

// The real speech recording (16 kHz PCM16 WAV: Chromium's fake microphone plays it).
export function speechWav() {
  const p = env.AVATAR_SPEECH_WAV;
  if (!p || !existsSync(p) || statSync(p).size === 0)
    skipOrFail('no real speech: pocketsphinx-testdata is missing (apt-get install pocketsphinx-testdata)');
  return p;
}

// Children started through spawnOwned(): killed (SIGKILL) on exit.
const children = new Set();
process.on('exit', () => {
  for (const c of children) if (c.exitCode === null && c.signalCode === null) c.kill('SIGKILL');
});
function spawnOwned(bin, args, opts) {
  const child = spawn(bin, args, opts);
  children.add(child);
  child.on('exit', () => children.delete(child));
  return child;
}

export async function playwright() {
  if (!existsSync(CHROMIUM)) skipOrFail(`${CHROMIUM} is missing (apt-get install chromium)`);
  if (!existsSync(join(SOURCE, 'client-web', 'node_modules', 'three')))
    skipOrFail('client-web/node_modules is missing (npm ci in client-web)');
  try {
    return (await import('playwright-core')).chromium;
  } catch {
    skipOrFail('playwright-core is missing (npm ci in tests/browser)');
  }
}

export async function launch(extraArgs = [], name = 'chromium') {
  const chromium = await playwright();
  const profile = join(TMP, `profile-${name}-${process.pid}`);
  const ctx = await chromium.launchPersistentContext(profile, {
    executablePath: CHROMIUM,
    headless: true,
    viewport: { width: 960, height: 600 },
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
      '--disable-background-networking', '--disable-component-update', '--disable-sync',
      ...extraArgs],
  });
  const close = ctx.close.bind(ctx);
  ctx.close = async () => { await close(); rmSync(profile, { recursive: true, force: true }); };
  return ctx;
}

// Console errors and uncaught exceptions of a page, for "no errors" checks.
export function watchErrors(page) {
  const errors = [];
  page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
  page.on('pageerror', (e) => errors.push(e.message));
  return errors;
}

// Reads a child's stdout until `re` matches; rejects after `ms`.
function waitOutput(child, re, ms, what) {
  return new Promise((resolve, reject) => {
    let out = '';
    const t = setTimeout(() => reject(new Error(`${what}: no ${re} within ${ms} ms: ${out}`)), ms);
    child.stdout.on('data', (d) => {
      out += d;
      const m = out.match(re);
      if (m) { clearTimeout(t); resolve(m); }
    });
    child.on('exit', (code) => { clearTimeout(t); reject(new Error(`${what} exited ${code}: ${out}`)); });
  });
}

// port 0: any free port; a given port: a restart where the page expects it.
// `extra`: more top-level config keys (configs/README.md).
export async function startDaemon(port = 0, extra = {}) {
  const config = join(TMP, `avatard-${process.pid}.json`);
  writeFileSync(config, JSON.stringify({
    port: 0, web_root: join(SOURCE, 'client-web'),
    rooms: { lobby: { controller: env.AVATAR_FIXTURE_CONTROLLER, model: env.AVATAR_FIXTURE_MODEL } },
    ...extra,
  }));
  await playwright(); // skip before starting anything when the browser side is missing
  const child = spawnOwned(join(env.AVATAR_BIN, 'avatard'), ['--config', config, '--port', String(port)],
    { stdio: ['ignore', 'pipe', 'inherit'] });
  const m = await waitOutput(child, /serving (http:\/\/127\.0\.0\.1:(\d+)\/)/, 20000, 'avatard');
  return {
    url: m[1], port: Number(m[2]),
    stop: () => new Promise((resolve) => {
      if (child.exitCode !== null) return resolve();
      child.on('exit', resolve);
      child.kill('SIGTERM');
    }),
  };
}

// The headless speaker (speaker.c): a real voice for an avatar.
export async function startSpeaker(port, name, wav, seconds) {
  const bin = join(env.AVATAR_BUILD_ROOT, 'tests', 'browser_speaker');
  const child = spawnOwned(bin, [String(port), 'lobby', name, wav, String(seconds)],
    { stdio: ['ignore', 'pipe', 'inherit'] });
  await waitOutput(child, /speaker: joined/, 15000, 'speaker');
  return { stop: () => { if (child.exitCode === null) child.kill('SIGTERM'); } };
}

export async function metrics(port) {
  const text = await (await fetch(`http://127.0.0.1:${port}/metrics`)).text();
  const values = {};
  for (const line of text.split('\n')) {
    const m = line.match(/^([a-z_]+)(?:\{[^}]*\})? ([0-9.e+-]+)$/);
    if (m) values[m[1]] = (values[m[1]] ?? 0) + Number(m[2]);
  }
  return values;
}

// Polls fn until it returns a truthy value; throws after `ms`.
export async function until(fn, ms, what) {
  const end = Date.now() + ms;
  for (;;) {
    const v = await fn();
    if (v) return v;
    if (Date.now() > end) throw new Error(`timed out waiting for ${what}`);
    await new Promise((r) => setTimeout(r, 100));
  }
}

// The stage's pixels, downsampled to 160x100 grey levels (in the page).
export function stagePixels(page) {
  return page.evaluate(() => {
    const src = document.getElementById('stage');
    const c = document.createElement('canvas');
    c.width = 160; c.height = 100;
    const g = c.getContext('2d');
    g.drawImage(src, 0, 0, c.width, c.height);
    const d = g.getImageData(0, 0, c.width, c.height).data;
    const out = [];
    for (let i = 0; i < d.length; i += 4) out.push((d[i] + d[i + 1] + d[i + 2]) / 3);
    return out;
  });
}

export function variance(px) {
  const mean = px.reduce((a, b) => a + b, 0) / px.length;
  return px.reduce((a, b) => a + (b - mean) ** 2, 0) / px.length;
}
