/** Entry point: build the app, then run the render loop. */
import { App } from './ui/app';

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
