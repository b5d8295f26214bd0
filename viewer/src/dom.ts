/** Small DOM helpers: elements by ID, the error banner, definition lists. */

import type { Message } from "./api.js";

export function byId<T extends HTMLElement = HTMLElement>(id: string): T {
  const element = document.getElementById(id);
  if (element === null) throw new Error(`the page has no #${id}`);
  return element as T;
}

/** Show `message` in the banner at the top of the page (replacing the previous one). */
export function showMessage(message: Message): void {
  byId("error-title").textContent = message.title;
  byId("error-detail").textContent = message.detail;
  byId("error").hidden = false;
}

export function hideMessage(): void {
  byId("error").hidden = true;
}

/** Fill a `<dl>` with `rows` (label, value); values that are empty are left out. */
export function fillList(list: HTMLElement, rows: [string, string][]): void {
  list.replaceChildren();
  for (const [label, value] of rows) {
    if (value === "") continue;
    const dt = document.createElement("dt");
    dt.textContent = label;
    const dd = document.createElement("dd");
    dd.textContent = value;
    list.append(dt, dd);
  }
}

/** A number with `digits` significant digits. */
export function num(value: unknown, digits = 4): string {
  const n = Number(value);
  return Number.isFinite(n) ? String(Number(n.toPrecision(digits))) : "";
}

export function vec(value: unknown, digits = 3): string {
  return Array.isArray(value) ? `(${value.map((v) => num(v, digits)).join(", ")})` : "";
}

/** A number input's value, or `undefined` when it is empty. */
export function optionalNumber(input: HTMLInputElement): number | undefined {
  const raw = input.value.trim();
  return raw === "" ? undefined : Number(raw);
}
