// test_view: the page at / in real Chromium against the real daemon: it
// loads with no console errors, joins the lobby, and when a headless speaker
// talks (real speech, LibriVox), renders that avatar as a figure (the stage's
// pixels change where it stands; a screenshot is kept under the build
// folder) whose pose changes over time as the daemon's events arrive; its
// level shows in dB, a silent speaker's as "—".
import test from 'node:test';
import assert from 'node:assert/strict';
import { join } from 'node:path';
import { TMP, launch, metrics, speechWav, stagePixels, startDaemon, startSpeaker, until,
  variance, watchErrors } from './harness.mjs';

const wav = speechWav();

test('the page joins, renders a talking avatar, and its pose follows the events', async () => {
  const daemon = await startDaemon();
  const browser = await launch([], 'view');
  let speaker;
  try {
    const page = await browser.newPage();
    const errors = watchErrors(page);
    await page.goto(daemon.url);
    await until(() => page.evaluate(() => avatarClient.joined() && /clips/.test(avatarClient.state())),
      20000, 'joined and library loaded');
    assert.match(await page.evaluate(() => avatarClient.state()), /joined lobby as listener/);
    const empty = await stagePixels(page);

    speaker = await startSpeaker(daemon.port, 'Ada', wav, 25);
    const avatar = await until(() => page.evaluate(() =>
      avatarClient.avatars().find((a) => a.name === 'Ada' && a.figure && a.transitions > 0)),
    15000, 'the speaker\'s avatar playing an event');
    assert.ok(avatar.id >= 0);

    // The figure is drawn: the stage differs from the empty room in many pixels.
    const shown = await stagePixels(page);
    const changed = shown.filter((v, i) => Math.abs(v - empty[i]) > 25).length / shown.length;
    assert.ok(variance(shown) > 50, `stage looks blank (variance ${variance(shown)})`);
    assert.ok(changed > 0.005, `only ${(changed * 100).toFixed(2)}% of the pixels show the avatar`);
    const shot = join(TMP, 'view.png');
    await page.screenshot({ path: shot });
    console.log(`screenshot: ${shot}; ${(changed * 100).toFixed(1)}% of the stage shows the avatar`);

    // Its pose changes over time, and it goes through several events (6 s is
    // longer than the library's longest segment, 4.6 s).
    const poses = [];
    for (let i = 0; i < 12; i++) {
      poses.push(await page.evaluate(() => avatarClient.avatars().find((a) => a.name === 'Ada')));
      await page.waitForTimeout(500);
    }
    const distinct = new Set(poses.map((p) => p.pose.toFixed(6))).size;
    assert.ok(distinct >= 6, `pose took only ${distinct} values in 12 samples`);
    assert.ok(poses[11].transitions > poses[0].transitions, 'no new event played in 6 s');
    // The panel shows the level of a talking avatar in dB, and "—" (not
    // "0 dB") for one that joined as a speaker and has sent no audio.
    assert.match(poses[11].level, /^-?\d+ dB$/, `Ada's level: ${poses[11].level}`);
    await page.evaluate((port) => {
      const ws = new WebSocket(`ws://127.0.0.1:${port}/`, 'avatar.v1');
      ws.onopen = () => ws.send(JSON.stringify({ type: 'hello', room: 'lobby', role: 'speaker', avatar: 'Quiet' }));
      window.quietSocket = ws;
    }, daemon.port);
    await until(() => page.evaluate(() => avatarClient.avatars().some((a) => a.name === 'Quiet')),
      10000, 'the silent speaker in the panel');
    await page.waitForTimeout(1000);
    const quiet = await page.evaluate(() => avatarClient.avatars().find((a) => a.name === 'Quiet'));
    assert.equal(quiet.level, '—', 'a speaker that sent no audio shows no level');
    const stats = await page.evaluate(() => avatarClient.stats());
    assert.ok(stats.events > 0 && stats.telemetry > 0, JSON.stringify(stats));
    // The side panel plots Ada's hand speed against her speech level, with r.
    const c = poses[11].coupling;
    assert.ok(c.speeds > 100 && c.levels > 10 && c.r !== null && Math.abs(c.r) <= 1,
      `coupling panel: ${JSON.stringify(c)}`);
    const caption = await page.locator('.avatar .coupling-r').first().textContent();
    assert.match(caption, /hands vs voice: r -?\d\.\d\d/);
    const m = await metrics(daemon.port);
    assert.ok(m.avatar_decisions_total > 0);
    assert.deepEqual(errors, [], 'console errors');
  } finally {
    speaker?.stop();
    await browser.close();
    await daemon.stop();
  }
});
