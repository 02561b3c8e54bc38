/** Entry point: build the app, then run the render loop. */
import { App } from './ui/app';
import { registerServiceWorker } from './ui/service-worker';

const app = new App();
(window as unknown as { tricmotion: App }).tricmotion = app; // for the browser test and the console

let last = performance.now();
function animate(now: number): void {
  const dt = (now - last) / 1000;
  last = now;
  app.tick(dt);
  requestAnimationFrame(animate);
}
requestAnimationFrame(animate);
void app.start();
// after the model: the service worker's install fetches the shell again (both onnxruntime .wasm
// files, about 45 MB), which should not slow the first visit's model download
void app.modelSettled.then(registerServiceWorker);
