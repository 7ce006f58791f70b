// test_coupling: the side panel's live coupling (client-web/js/coupling.js).
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { Coupling, pearson, movingAverage, WINDOW_S, STEP_S } from '../../client-web/js/coupling.js';

test('moving average and Pearson r', () => {
  assert.deepEqual(movingAverage([1, 2, 3, 4, 5], 3), [1.5, 2, 3, 4, 4.5]);
  assert.equal(pearson([1, 2, 3], [6, 4, 2]), -1);
  assert.equal(pearson([1, 2, 3], [2, 2, 2]), null);
});

test('hands that follow the voice couple; hands that do not, do not', () => {
  const follow = new Coupling(), steady = new Coupling();
  for (let t = 0; t < 12; t += 0.016) { // frames
    const loud = Math.sin(t * 1.3) > 0 ? 1 : 0;
    follow.addSpeed(t, 0.1 + 0.6 * loud);
    steady.addSpeed(t, 0.3 + 0.01 * Math.sin(t * 40));
  }
  for (let t = 0; t < 12; t += 0.2) { // telemetry
    const loud = Math.sin(t * 1.3) > 0 ? 1 : 0;
    follow.addLevel(t, -40 + 25 * loud);
    steady.addLevel(t, -40 + 25 * loud);
  }
  assert.ok(follow.r(12) > 0.9, `follow: ${follow.r(12)}`);
  assert.ok(Math.abs(steady.r(12)) < 0.5, `steady: ${steady.r(12)}`);
  const g = follow.grid(12);
  assert.equal(g.t.length, Math.round(WINDOW_S / STEP_S));
  assert.ok(g.speed.every((v) => v !== null) && g.level.every((v) => v !== null));
});

test('no figure: no r', () => {
  const c = new Coupling();
  c.addLevel(0, -30);
  assert.equal(c.r(5), null);
});
