// Live pages: a view refreshes itself through one poller.

import { problemText, request } from './api.js';
import { clear, h, view } from './dom.js';
import { ACTIVE } from './format.js';

const POLL_MS = 1500;

// Calls fn every POLL_MS while it returns true (something is active).
export function poller(fn) {
  let timer = null;
  let running = false;
  let again = false;
  let againNow = false;
  let stopped = false;
  const tick = async () => {
    timer = null;
    if (stopped) return;
    if (document.hidden) { again = true; return; }
    running = true;
    let more = false;
    try { more = await fn(); } catch (e) { more = true; }
    running = false;
    if (!stopped && (more || again)) {
      timer = setTimeout(tick, againNow ? 0 : POLL_MS);
      again = false;
      againNow = false;
    }
  };
  const onVisible = () => { if (!document.hidden && again && !timer && !running) { again = false; tick(); } };
  document.addEventListener('visibilitychange', onVisible);
  return {
    kick(now = false) {
      if (stopped) return;
      if (running) { again = true; againNow = againNow || now; return; }
      if (timer && !now) return;
      clearTimeout(timer);
      timer = setTimeout(tick, now ? 0 : POLL_MS);
    },
    stop() {
      stopped = true;
      clearTimeout(timer);
      document.removeEventListener('visibilitychange', onVisible);
    },
  };
}

// The poller of a job's or a sweep's page (ctx.poll): render(it) on every
// answer of GET path while it is active; one that is not there (404) says
// so in place of the page, other errors go to statusEl.
export function follow(ctx, path, noun, render, statusEl) {
  ctx.poll = poller(async () => {
    try {
      const item = await request(path);
      if (ctx.gone) return false;
      render(item);
      return ACTIVE.has(item.state);
    } catch (err) {
      if (err.status === 404) {
        clear(view()).append(h('p', { class: 'crumbs' }, h('a', { href: '#/' }, '← All jobs and sweeps')),
          h('h1', null, `No such ${noun}`), h('p', null, problemText(err)));
        return false;
      }
      statusEl.textContent = problemText(err);
      return err.status === 0 || err.status >= 500;
    }
  });
  ctx.poll.kick(true);
}
