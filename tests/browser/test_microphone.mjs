// test_microphone: the Talk path in real Chromium. Its fake microphone plays
// a real speech recording; pressing Talk rejoins as `both`, encodes with
// WebCodecs Opus and sends audio frames; the daemon's /metrics must show the
// frames received and decisions made, and the page's own avatar appears and
// plays events. Releasing Talk ends the spurt with a bare END_OF_TALK
// marker, which the daemon must accept (no error comes back). As a speaker
// the page shows one button per welcome.gestures; clicking one makes the
// daemon send an event flagged REQUESTED (seen on the page's own socket).
import test from 'node:test';
import assert from 'node:assert/strict';
import { launch, metrics, speechWav, startDaemon, until, watchErrors } from './harness.mjs';

const wav = speechWav();

test('Talk sends the microphone as Opus, and the daemon decides from it', async () => {
  const daemon = await startDaemon();
  const browser = await launch(['--use-fake-ui-for-media-stream', '--use-fake-device-for-media-stream',
    `--use-file-for-fake-audio-capture=${wav}`], 'mic');
  try {
    const page = await browser.newPage();
    const errors = watchErrors(page);
    let lastWelcome = null, requested = 0;
    page.on('websocket', (ws) => ws.on('framereceived', ({ payload }) => {
      if (typeof payload === 'string') {
        // one message, or a batch of them (the page says hello.batch)
        const welcome = [].concat(JSON.parse(payload)).find((m) => m.type === 'welcome');
        if (welcome) lastWelcome = welcome;
      } else if (payload[0] === 0x81) { // events: flags at 24 of each 28-byte record
        for (let i = 4; i + 28 <= payload.length; i += 28) requested += (payload.readUInt16LE(i + 24) & 8) ? 1 : 0;
      }
    }));
    await page.goto(`${daemon.url}?name=Mic`);
    await until(() => page.evaluate(() => avatarClient.joined()), 20000, 'joined');
    const before = await metrics(daemon.port);

    await page.click('#talk');
    await until(() => page.evaluate(() => avatarClient.role() === 'both'), 10000, 'rejoined as both');
    await until(() => page.evaluate(() => avatarClient.stats().sent >= 100), 15000, '100 packets sent');
    const after = await until(async () => {
      const m = await metrics(daemon.port);
      const frames = m.avatar_audio_frames_in_total - (before.avatar_audio_frames_in_total ?? 0);
      return frames >= 100 && m.avatar_decisions_total > (before.avatar_decisions_total ?? 0) ? m : null;
    }, 10000, 'the daemon to receive the frames and decide');
    const mine = await until(() => page.evaluate(() =>
      avatarClient.avatars().find((a) => a.name === 'Mic' && a.transitions > 0)), 10000, 'own avatar moving');
    console.log(`audio frames in: ${after.avatar_audio_frames_in_total}, decisions: ` +
      `${after.avatar_decisions_total}, own avatar transitions: ${mine.transitions}`);

    const gestures = lastWelcome?.gestures ?? [];
    assert.ok(gestures.length > 0, 'the speaker\'s welcome lists gestures');
    assert.equal(await page.locator('#gestures button').count(), gestures.length, 'one button per gesture');
    assert.ok((await page.locator('#styles input').count()) === (lastWelcome.styles ?? []).length,
      'one slider per style');
    await page.click(`#gestures button:text-is("${gestures[0]}")`);
    await until(() => requested > 0, 5000, 'an event flagged REQUESTED after the click');
    console.log(`clicked '${gestures[0]}': ${requested} REQUESTED event(s)`);

    await page.click('#talk');
    await until(async () => (await page.textContent('#talk')) === 'Talk', 5000, 'Talk released');
    await until(() => page.evaluate(() => avatarClient.stats().ended), 5000, 'the END_OF_TALK marker sent');
    await page.waitForTimeout(1000); // an error for the marker would be shown by now
    assert.equal(await page.isHidden('#note'), true, await page.textContent('#note'));
    assert.deepEqual(errors, [], 'console errors');
  } finally {
    await browser.close();
    await daemon.stop();
  }
});
