/**
 * Registers the service worker (web/sw.js: the app shell offline) in production and test builds.
 * Never under the Vite dev server: it has no built sw.js, and a cached shell would hide each edit.
 * A browser that refuses it (no service workers, storage blocked) gets the page as before: nothing
 * to tell the user.
 */
export function registerServiceWorker(): void {
  if (!import.meta.env.PROD || !('serviceWorker' in navigator)) return;
  navigator.serviceWorker.register(new URL('sw.js', document.baseURI)).catch((e: unknown) => {
    console.warn(`tricmotion: no offline copy of the page (the service worker did not register: ${e instanceof Error ? e.message : String(e)})`);
  });
}
