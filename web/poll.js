// Live pages: a view refreshes itself through one poller.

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
