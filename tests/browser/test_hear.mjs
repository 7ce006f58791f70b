// test_hear: the web client's voice path, mute and reconnect (issue 23,
// item 18), in real Chromium against the real daemon. A headless speaker
// talks (real AMI speech, relayed by the room); after "Enable sound" the
// page feeds the relayed Opus to WebCodecs' AudioDecoder and gets PCM back
// (counted by wrapping the page's AudioDecoder; none before the click);
// muting that avatar stops its decoding, unmuting resumes it. Then the
// daemon is stopped (SIGTERM: close 4024 shutting_down) and started again on
// the same port: the page says it is retrying, reconnects by itself with
// backoff, is welcomed again and hears a new speaker.
//
// The decoded voice is scheduled in Web Audio (stats().played). Headless
// Chromium rendering the stage in software GL on two loaded cores decodes
// slower than real time (about 40 packets a second of the 50 that come), so
// with the default 150 ms playout delay every decoded packet is already past
// its play time and hear.js drops it as late, as it should; the daemon here
// runs with a 2 s look-ahead (the playout delay), which the decoder's lag
// stays inside for the first seconds.
import test from 'node:test';
import assert from 'node:assert/strict';
import { launch, speechWav, startDaemon, startSpeaker, until, watchErrors } from './harness.mjs';

const wav = speechWav();
const decoded = (page) => page.evaluate(() => window.__decoded);

// Counts the PCM frames the page's AudioDecoders give back.
function countDecoded() {
  window.__decoded = 0;
  const Decoder = window.AudioDecoder;
  if (!Decoder) return;
  window.AudioDecoder = class extends Decoder {
    constructor(init) {
      super({ ...init, output: (d) => { window.__decoded++; init.output(d); } });
    }
  };
}

test('voices are decoded, mute stops one, and the page reconnects after a daemon restart', async () => {
  const LOOK_AHEAD = { look_ahead_ms: 2000 };
  let daemon = await startDaemon(0, LOOK_AHEAD);
  const port = daemon.port;
  const browser = await launch(['--autoplay-policy=no-user-gesture-required'], 'hear');
  let speaker;
  try {
    const page = await browser.newPage();
    await page.addInitScript(countDecoded);
    const errors = watchErrors(page);
    await page.goto(daemon.url);
    await until(() => page.evaluate(() => avatarClient.joined() && /clips/.test(avatarClient.state())),
      20000, 'joined and library loaded');
    speaker = await startSpeaker(port, 'Bea', wav, 60);
    await until(() => page.evaluate(() => avatarClient.avatars().some((a) => a.name === 'Bea')),
      15000, 'the speaker\'s avatar');

    // The voice: nothing is decoded before sound is enabled, then it is.
    await page.waitForTimeout(1500);
    assert.ok((await page.evaluate(() => avatarClient.stats().relay)) > 25, 'relayed packets arrive');
    assert.equal(await decoded(page), 0, 'nothing is decoded before "Enable sound"');
    await page.click('#sound');
    assert.equal(await page.locator('#sound').textContent(), 'Sound on');
    await until(async () => (await decoded(page)) >= 25, 15000, 'relayed voice packets decoded');
    await until(() => page.evaluate(() => avatarClient.stats().played > 10), 10000,
      'decoded voice scheduled in Web Audio at its server time');

    // Mute: Bea's checkbox stops her voice; unmuting brings it back.
    const mute = page.locator('.mute input').first();
    await mute.check();
    // what the decoder had queued before the click still comes out (it runs
    // up to a second behind here): wait until it has
    let last = -1;
    await until(async () => {
      const now = await decoded(page);
      const still = now === last;
      last = now;
      await page.waitForTimeout(700);
      return still;
    }, 10000, 'the decoder to drain after mute');
    const m0 = await decoded(page);
    await page.waitForTimeout(2000);
    const m1 = await decoded(page);
    assert.ok(m1 - m0 <= 2, `muted, yet ${m1 - m0} packets decoded in 2 s`);
    await mute.uncheck();
    await until(async () => (await decoded(page)) >= m1 + 25, 10000, 'the voice again after unmute');

    // Reconnect after a daemon restart on the same port.
    speaker.stop();
    await daemon.stop();
    await until(() => page.evaluate(() => /retrying/.test(avatarClient.state())), 10000,
      'the page saying it retries');
    assert.equal(await page.evaluate(() => avatarClient.joined()), false);
    daemon = await startDaemon(port, LOOK_AHEAD);
    await until(() => page.evaluate(() => avatarClient.joined() &&
      /joined lobby as listener/.test(avatarClient.state())), 40000, 'rejoined after the restart');
    speaker = await startSpeaker(port, 'Cal', wav, 20);
    await until(() => page.evaluate(() => avatarClient.avatars().some((a) => a.name === 'Cal' &&
      a.transitions > 0)), 15000, 'a new speaker\'s avatar playing on the new daemon');
    const r0 = await decoded(page);
    await until(async () => (await decoded(page)) >= r0 + 25, 15000, 'voices decoded after the restart');
    // The reconnect's own console noise (the refused first tries) is not an error of the page.
    assert.deepEqual(errors.filter((e) => !/WebSocket|ERR_CONNECTION_REFUSED/.test(e)), [],
      'console errors');
  } finally {
    speaker?.stop();
    await browser.close();
    await daemon.stop();
  }
});
