/** The page's side of the generator worker: starts it, restarts it after a crash, forwards messages. */
import type { BackendName, FromWorker, ToWorker } from '../worker/protocol';

export interface ClientEvents {
  message(m: FromWorker): void;
  /** the worker died (uncaught error); it has been restarted and asked to load again */
  crashed(reason: string): void;
}

export class GeneratorClient {
  private worker: Worker | null = null;
  private loadArgs: { baseUrl: string; backend: 'auto' | BackendName } | null = null;

  constructor(private readonly events: ClientEvents) {}

  /** (Re)start the worker and load the model with this backend choice. */
  load(baseUrl: string, backend: 'auto' | BackendName): void {
    this.loadArgs = { baseUrl, backend };
    this.restart();
  }

  generate(m: Extract<ToWorker, { type: 'generate' }>): void {
    this.send(m);
  }

  edit(m: Extract<ToWorker, { type: 'edit' }>): void {
    this.send(m);
  }

  cancel(id: number): void {
    this.send({ type: 'cancel', id });
  }

  /** Test hook (test builds only, see protocol.ts TestHook): make the worker throw outside any handler. */
  crashForTest(): void {
    if (import.meta.env.MODE !== 'test') throw new Error('crashForTest exists only in test builds (npm run build:test)');
    this.send({ type: 'crash' });
  }

  private send(m: ToWorker): void {
    if (!this.worker) throw new Error('the generator is not running');
    this.worker.postMessage(m);
  }

  private restart(): void {
    this.worker?.terminate();
    const w = new Worker(new URL('../worker/generator.worker.ts', import.meta.url), { type: 'module', name: 'tricmotion-generator' });
    w.onmessage = (e: MessageEvent<FromWorker>) => this.events.message(e.data);
    w.onerror = (e: ErrorEvent) => {
      e.preventDefault();
      if (w !== this.worker) return;
      this.restart();
      this.events.crashed(e.message || 'unknown error');
    };
    w.onmessageerror = () => this.events.crashed('a message from the generator could not be read');
    this.worker = w;
    if (this.loadArgs) w.postMessage({ type: 'load', ...this.loadArgs } satisfies ToWorker);
  }
}
