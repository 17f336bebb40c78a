// The snapshot player of a job page: one snapshot picture at a time (each
// disk at its own size, as the server draws it), with Prev, Play/Pause,
// Next, a slider and the arrow keys, a switch that colours the disks by
// their local |psi_6| (.svg?color=psi6), the next frame fetched ahead, and
// links to the shown snapshot's files.

import { problemText } from './api.js';
import { add, clear, h } from './dom.js';
import { num } from './format.js';
import { pictureUrl, showPicture } from './svg.js';

const PLAY_MS = 450;

// Returns { section, stop }: the player's element, and what stops its playing.
export function snapshotPlayer(jobId, snapshots) {
  const img = h('img', { id: 'snapshot-image', alt: '' });
  const caption = h('figcaption', { id: 'snapshot-caption', 'aria-live': 'polite' });
  const prev = h('button', { type: 'button', id: 'snapshot-prev', 'aria-label': 'Previous snapshot' }, '◀ Prev');
  const play = h('button', { type: 'button', id: 'snapshot-play', 'aria-pressed': 'false' }, '▶ Play');
  const next = h('button', { type: 'button', id: 'snapshot-next', 'aria-label': 'Next snapshot' }, 'Next ▶');
  const slider = h('input', { type: 'range', id: 'snapshot-position', min: 0, max: Math.max(0, snapshots.length - 1), value: 0, step: 1 });
  const status = h('p', { class: 'hint', id: 'snapshot-status' });
  const byOrder = h('input', { type: 'checkbox', id: 'snapshot-psi6' });
  const files = h('p', { class: 'hint', id: 'snapshot-files' });
  const section = h('section', { id: 'snapshot-player', class: 'panel player', 'aria-labelledby': 'snapshot-title', 'data-position': '0' },
    h('h2', { id: 'snapshot-title' }, 'Snapshots'),
    h('figure', null, h('div', { class: 'picture' }, img), caption),
    h('div', { class: 'controls' }, prev, play, next,
      h('label', { for: slider.id, class: 'slider' }, h('span', { class: 'visually-hidden' }, 'Snapshot'), slider),
      h('span', { class: 'toggle' }, byOrder, h('label', { for: byOrder.id }, 'Colour by |ψ₆|'))),
    files, status);
  const showFiles = (s) => {
    const base = `/v1/jobs/${encodeURIComponent(jobId)}/snapshots/${s.index}`;
    const name = `${jobId}-snapshot-${s.index}`;
    add(clear(files), ['This snapshot: ', [['JSON', '', 'json'], ['CSV', '.csv', 'csv'], ['LAMMPS dump', '.dump', 'dump'], ['VTK', '.vtk', 'vtk'], ['SVG', '.svg', 'svg'], ['SVG by |ψ₆|', '.svg?color=psi6', 'psi6.svg']]
      .map(([label, suffix, ext], k) => [k ? ' · ' : '', h('a', { href: base + suffix, download: `${name}.${ext}` }, label)])]);
  };
  if (!snapshots.length) {
    clear(section).append(h('h2', { id: 'snapshot-title' }, 'Snapshots'), h('p', null, 'This job kept no snapshots.'));
    return { section, stop() {} };
  }
  const urls = new Map();
  let pos = 0;
  let timer = null;
  let playing = false;
  let shown = -1;
  const urlOf = (i) => {
    if (!urls.has(i)) {
      const s = snapshots[i];
      const path = s.href ? `${s.href}.svg` : `/v1/jobs/${encodeURIComponent(jobId)}/snapshots/${s.index}.svg`;
      const p = pictureUrl(byOrder.checked ? `${path}?color=psi6` : path);
      p.catch(() => urls.delete(i));
      urls.set(i, p);
    }
    return urls.get(i);
  };
  const describe = (s, i) => {
    const what = s.kind === 'settled' || s.period < 0 ? 'the settled bed before shaking' : `period ${s.period}`;
    return `Snapshot ${i + 1} of ${snapshots.length}: ${what}, t = ${num(s.time)}, bottom at y = ${num(Math.abs(s.bottom_y) < 1e-9 ? 0 : s.bottom_y, 3)}, ${s.particles} particles`;
  };
  async function show(i) {
    pos = (i + snapshots.length) % snapshots.length;
    slider.value = String(pos);
    prev.disabled = !playing && pos === 0;
    next.disabled = !playing && pos === snapshots.length - 1;
    const want = pos;
    try {
      const url = await urlOf(want);
      if (want !== pos) return;
      await showPicture(img, url);
      if (want !== pos) return;
      shown = want;
      const s = snapshots[want];
      showFiles(s);
      img.alt = describe(s, want);
      caption.textContent = describe(s, want);
      section.dataset.position = String(want);
      status.textContent = '';
      urlOf((want + 1) % snapshots.length);  // the next frame, ahead
    } catch (err) {
      status.textContent = `Snapshot ${want + 1}: ${problemText(err)}`;
      if (playing) setPlaying(false);
    }
  }
  function setPlaying(on) {
    playing = on;
    play.setAttribute('aria-pressed', String(on));
    play.textContent = on ? '❚❚ Pause' : '▶ Play';
    clearTimeout(timer);
    if (on) {
      const step = async () => {
        if (!playing) return;
        await show(pos + 1);
        if (playing) timer = setTimeout(step, PLAY_MS);
      };
      timer = setTimeout(step, shown === pos ? 0 : PLAY_MS);
    } else {
      prev.disabled = pos === 0;
      next.disabled = pos === snapshots.length - 1;
    }
  }
  prev.addEventListener('click', () => { setPlaying(false); show(pos - 1); });
  next.addEventListener('click', () => { setPlaying(false); show(pos + 1); });
  play.addEventListener('click', () => setPlaying(!playing));
  slider.addEventListener('input', () => { setPlaying(false); show(Number(slider.value)); });
  byOrder.addEventListener('change', () => {
    urls.clear();
    section.dataset.colour = byOrder.checked ? 'psi6' : 'none';
    show(pos);
  });
  section.addEventListener('keydown', (ev) => {
    if (ev.target === slider) return;
    if (ev.key === 'ArrowLeft') { ev.preventDefault(); setPlaying(false); show(pos - 1); }
    if (ev.key === 'ArrowRight') { ev.preventDefault(); setPlaying(false); show(pos + 1); }
  });
  show(0);
  return { section, stop() { playing = false; clearTimeout(timer); } };
}
