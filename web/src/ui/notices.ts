/** The notice list in the sidebar: info, warnings and errors, each dismissable, replaceable by key. */

export type Level = 'info' | 'warn' | 'error';

export class Notices {
  constructor(private readonly list: HTMLUListElement) {}

  /** Show a message; a message with the same key replaces the earlier one. `action`: a button in
   * the message that runs it (the message stays until it is cleared or dismissed). */
  show(level: Level, text: string, key?: string, action?: { label: string; run: () => void }): void {
    if (key) this.clear(key);
    const li = document.createElement('li');
    li.className = level;
    li.dataset.level = level;
    if (key) li.dataset.key = key;
    li.textContent = text;
    if (action) {
      const act = document.createElement('button');
      act.type = 'button';
      act.className = 'action';
      act.textContent = action.label;
      act.addEventListener('click', action.run);
      li.append(' ', act);
    }
    const close = document.createElement('button');
    close.type = 'button';
    close.textContent = '×';
    close.title = 'Dismiss';
    close.addEventListener('click', () => li.remove());
    li.append(close);
    this.list.append(li);
    this.list.scrollTop = this.list.scrollHeight;   // the list scrolls when it is long: the newest in sight
  }

  clear(key: string): void {
    for (const li of this.list.querySelectorAll<HTMLLIElement>('li')) if (li.dataset.key === key) li.remove();
  }
}
