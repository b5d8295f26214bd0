/**
 * Patterns: the form for new ones, built from the service's own OpenAPI description (the
 * generator parameters of each kind, their defaults, bounds and help), and the 3D preview
 * of a pattern's cells (`GET /v1/patterns/{id}/cells`) in the pattern frame: origin at the
 * impact, +z into the object, the region [-1, 1]³.
 */

import { THREE } from "./vendor.js";
import type { PatternCells } from "./api.js";

type Json = Record<string, unknown>;

export interface ParamField {
  name: string;
  kind: "integer" | "number" | "boolean" | "enum" | "vector" | "points";
  required: boolean;
  nullable: boolean;
  defaultValue: unknown;
  minimum?: number;
  maximum?: number;
  options?: string[];
  help: string;
}

/** Each pattern kind's parameters, from `components.schemas.PatternParams`. */
export function patternKinds(openapi: Json): Map<string, ParamField[]> {
  const schemas = ((openapi["components"] as Json)["schemas"] ?? {}) as Record<string, Json>;
  const mapping = ((schemas["PatternParams"]?.["discriminator"] as Json)?.["mapping"] ?? {}) as Record<string, string>;
  const kinds = new Map<string, ParamField[]>();
  for (const [kind, ref] of Object.entries(mapping)) {
    const schema = schemas[ref.split("/").pop()!];
    if (schema === undefined) continue;
    const required = new Set((schema["required"] as string[] | undefined) ?? []);
    const fields: ParamField[] = [];
    for (const [name, prop] of Object.entries((schema["properties"] ?? {}) as Record<string, Json>)) {
      if (name === "kind") continue;
      fields.push(field(name, prop, required.has(name)));
    }
    kinds.set(kind, fields);
  }
  return kinds;
}

function field(name: string, prop: Json, required: boolean): ParamField {
  const variants = (prop["anyOf"] as Json[] | undefined) ?? [prop];
  const nullable = variants.some((v) => v["type"] === "null");
  const main = variants.find((v) => v["type"] !== "null") ?? prop;
  const base: ParamField = {
    name,
    kind: "number",
    required,
    nullable,
    defaultValue: prop["default"],
    help: String(prop["description"] ?? prop["title"] ?? name),
  };
  if (typeof main["minimum"] === "number") base.minimum = main["minimum"];
  if (typeof main["maximum"] === "number") base.maximum = main["maximum"];
  if (Array.isArray(main["enum"])) return { ...base, kind: "enum", options: (main["enum"] as unknown[]).map(String) };
  if (main["type"] === "boolean") return { ...base, kind: "boolean" };
  if (main["type"] === "integer") return { ...base, kind: "integer" };
  if (main["type"] === "array") {
    const items = main["items"] as Json | undefined;
    return { ...base, kind: items?.["type"] === "array" || items?.["prefixItems"] ? "points" : "vector" };
  }
  return base;
}

/** Inputs for `fields` in `form` (replacing what was there). */
export function renderFields(form: HTMLElement, fields: ParamField[]): void {
  form.replaceChildren();
  for (const f of fields) {
    const label = document.createElement("label");
    label.title = f.help;
    label.append(`${f.name.replaceAll("_", " ")} `);
    let input: HTMLInputElement | HTMLSelectElement | HTMLTextAreaElement;
    if (f.kind === "enum") {
      input = document.createElement("select");
      for (const option of f.options ?? []) input.append(new Option(option, option));
      input.value = String(f.defaultValue ?? f.options?.[0] ?? "");
    } else if (f.kind === "points") {
      input = document.createElement("textarea");
      input.placeholder = "[[0, 0, 0.5], [0.3, 0.1, -0.2]]";
    } else {
      const box = document.createElement("input");
      if (f.kind === "boolean") {
        box.type = "checkbox";
        box.checked = f.defaultValue === true;
      } else if (f.kind === "vector") {
        box.type = "text";
        box.value = Array.isArray(f.defaultValue) ? f.defaultValue.join(", ") : "";
        box.placeholder = f.nullable ? "derived" : "x, y, z";
      } else {
        box.type = "number";
        box.step = f.kind === "integer" ? "1" : "any";
        if (f.minimum !== undefined) box.min = String(f.minimum);
        if (f.maximum !== undefined) box.max = String(f.maximum);
        const fallback = f.name === "cells" ? 64 : "";
        box.value = String(f.defaultValue ?? fallback);
      }
      input = box;
    }
    input.name = f.name;
    input.dataset["kind"] = f.kind;
    label.append(input);
    form.append(label);
  }
}

/** The generator parameters the form's inputs hold (`kind` included). */
export function readFields(kind: string, form: HTMLElement): Record<string, unknown> {
  const params: Record<string, unknown> = { kind };
  for (const input of form.querySelectorAll<HTMLInputElement>("input, select, textarea")) {
    const raw = input.value.trim();
    const type = input.dataset["kind"];
    if (type === "boolean") params[input.name] = input.checked;
    else if (raw === "") continue;
    else if (type === "integer") params[input.name] = Number.parseInt(raw, 10);
    else if (type === "number") params[input.name] = Number(raw);
    else if (type === "vector") params[input.name] = raw.split(/[\s,]+/).filter(Boolean).map(Number);
    else if (type === "points") params[input.name] = JSON.parse(raw) as unknown;
    else params[input.name] = raw;
  }
  return params;
}

/** The cells as solid, slightly shrunk polyhedra with one colour each, and the impact axis. */
export function cellsPreview(cells: PatternCells): THREE.Group {
  const positions: number[] = [];
  const normals: number[] = [];
  const colors: number[] = [];
  const color = new THREE.Color();
  cells.cells.forEach((cell, index) => {
    const vertices = cell["vertices"] as number[][];
    const faces = cell["faces"] as number[][];
    const faceNormals = cell["normals"] as number[][];
    const site = new THREE.Vector3(...((cell["centroid"] ?? cell["site"]) as [number, number, number]));
    color.setHSL((index * 0.618034) % 1, 0.55, 0.58);
    const corner = (i: number): THREE.Vector3 => new THREE.Vector3(...(vertices[i] as [number, number, number])).lerp(site, 0.12);
    faces.forEach((face, f) => {
      const n = faceNormals[f] ?? [0, 0, 1];
      for (let k = 1; k + 1 < face.length; k += 1) {
        for (const i of [face[0]!, face[k]!, face[k + 1]!]) {
          const p = corner(i);
          positions.push(p.x, p.y, p.z);
          normals.push(n[0]!, n[1]!, n[2]!);
          colors.push(color.r, color.g, color.b);
        }
      }
    });
  });
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute("position", new THREE.Float32BufferAttribute(positions, 3));
  geometry.setAttribute("normal", new THREE.Float32BufferAttribute(normals, 3));
  geometry.setAttribute("color", new THREE.Float32BufferAttribute(colors, 3));
  const group = new THREE.Group();
  group.add(new THREE.Mesh(geometry, new THREE.MeshStandardMaterial({ vertexColors: true, roughness: 0.8, side: THREE.DoubleSide })));
  const arrow = new THREE.ArrowHelper(new THREE.Vector3(0, 0, 1), new THREE.Vector3(0, 0, -2.1), 0.9, 0xffd23f, 0.25, 0.15);
  group.add(arrow);
  return group;
}
