/**
 * The fracture viewer's entry point: wires the page's controls to the app and exposes a
 * small test hook on `window.cleaveViewer` (state, fragment positions, deterministic
 * physics steps, page points to click), so browser tests never wait on timings.
 */

import "./viewer.css";
import { Api, describe, type PatternInfo, type PatternParams } from "./api.js";
import { App, type FractureControls } from "./app.js";
import { bodyFromMeta, bodyFromNode, principal, tensorOf, type BodySpec } from "./bodies.js";
import { byId, fillList, hideMessage, num, optionalNumber, showMessage, vec } from "./dom.js";
import { cellsPreview, patternKinds, readFields, renderFields, type ParamField } from "./patterns.js";
import { initPhysics, STEP_SECONDS } from "./physics.js";
import { INTERIOR_HIGHLIGHT, disposeObject, type Piece } from "./pieces.js";
import { Stage, type Hit } from "./stage.js";
import { THREE } from "./vendor.js";

type Mode = "fracture" | "inspect" | "swap";

const PREFERRED_PATTERN = "uniform-64";
const CLICK_SLOP = 5;

class Page {
  readonly api = new Api(new URL(".", window.location.href).href);
  readonly stage = new Stage(byId<HTMLCanvasElement>("view"));
  /** Made once Rapier's WASM module is loaded. */
  app!: App;
  ready = false;
  patterns: PatternInfo[] = [];
  /** Cells in the pattern preview (0: none shown). */
  previewCells = 0;
  kinds = new Map<string, ParamField[]>();

  get mode(): Mode {
    const checked = document.querySelector<HTMLInputElement>('input[name="mode"]:checked');
    return (checked?.value ?? "fracture") as Mode;
  }

  controls(): FractureControls {
    const out: FractureControls = {
      pattern: byId<HTMLSelectElement>("pattern").value,
      seed: Number.parseInt(byId<HTMLInputElement>("seed").value || "0", 10),
    };
    const radius = optionalNumber(byId<HTMLInputElement>("radius"));
    const scale = optionalNumber(byId<HTMLInputElement>("scale"));
    const speed = optionalNumber(byId<HTMLInputElement>("speed"));
    if (radius !== undefined) out.radius = radius;
    if (scale !== undefined) out.scale = scale;
    if (speed !== undefined) out.speed = speed;
    return out;
  }

  async boot(): Promise<void> {
    const key = byId<HTMLInputElement>("api-key");
    key.value = this.api.apiKey;
    key.addEventListener("change", () => this.api.setApiKey(key.value));
    byId("error-close").addEventListener("click", hideMessage);
    try {
      await initPhysics();
    } catch (error) {
      showMessage(describe(error));
      return;
    }
    this.app = new App(this.api, this.stage);
    this.app.onChange = () => this.refresh();
    this.bindStage();
    this.bindPanel();
    await this.app.track(async () => {
      this.kinds = patternKinds(await this.api.openapi());
      this.fillKinds();
      await this.loadPatterns();
      await this.loadMeshes();
    });
    this.ready = true;
    this.refresh();
  }

  // -- lists --------------------------------------------------------------------------------

  async loadMeshes(select?: string): Promise<void> {
    const meshes = await this.api.client.listMeshes();
    meshes.sort((a, b) => Number(b.name === "sample") - Number(a.name === "sample"));
    const list = byId<HTMLSelectElement>("mesh");
    list.replaceChildren(
      ...meshes.map((m) => new Option(`${m.name ?? m.id} · ${m.triangles} triangles`, m.id)),
    );
    const chosen = select ?? meshes[0]?.id;
    if (chosen !== undefined) {
      list.value = chosen;
      await this.selectMesh(chosen);
    }
  }

  async selectMesh(id: string): Promise<void> {
    await this.app.selectMesh(id);
    this.showMeshInfo();
    byId<HTMLInputElement>("show-hulls").dispatchEvent(new Event("change"));
    if (this.mode === "swap") await this.loadVariantSets();
  }

  showMeshInfo(): void {
    const mesh = this.app.mesh;
    if (mesh === null) return;
    const d = mesh.diagnosis;
    const cuts = d["self_intersections"] as Record<string, unknown> | undefined;
    const dec = mesh.decomposition;
    const [lo, hi] = mesh.bounds as [number[], number[]];
    fillList(byId("mesh-info"), [
      ["id", mesh.id],
      ["triangles", String(mesh.triangles)],
      ["volume", num(mesh.volume)],
      ["size", vec(hi!.map((h, i) => h - lo![i]!))],
      ["closed", String(d["closed"])],
      ["boundary loops", String(d["boundary_loops"] ?? "")],
      ["non-manifold edges", String(d["non_manifold_edges"] ?? "")],
      ["self-intersections", cuts === undefined ? "" : String(cuts["crossing_triangle_pairs"] ?? "")],
      ["plan", ((d["plan"] as string[] | undefined) ?? []).join("; ")],
      ["repairs", mesh.repairs.length === 0 ? "none" : mesh.repairs.join("; ")],
      ["hulls", `${String(dec["pieces"])} (coverage ${num(Number(dec["coverage"]) * 100, 4)} %, excess ${num(Number(dec["excess"]) * 100, 3)} %)`],
    ]);
  }

  async loadPatterns(select?: string): Promise<void> {
    this.patterns = await this.api.client.listPatterns();
    this.patterns.sort((a, b) => (a.name ?? "~" + a.id).localeCompare(b.name ?? "~" + b.id));
    const list = byId<HTMLSelectElement>("pattern");
    list.replaceChildren(
      ...this.patterns.map((p) => new Option(`${p.name ?? p.id.slice(0, 12)} · ${p.kind} · ${p.cells} cells`, p.id)),
    );
    const preferred = this.patterns.find((p) => p.name === PREFERRED_PATTERN)?.id;
    list.value = select ?? preferred ?? this.patterns[0]?.id ?? "";
    await this.previewPattern();
  }

  async previewPattern(): Promise<void> {
    const id = byId<HTMLSelectElement>("pattern").value;
    const on = byId<HTMLInputElement>("preview-cells").checked;
    this.stage.previewVisible = on && id !== "";
    this.previewCells = 0;
    if (this.stage.previewVisible) {
      const cells = await this.api.client.patternCells(id);
      for (const old of this.stage.preview.children.filter((c) => c.type === "Group")) {
        this.stage.preview.remove(old);
        disposeObject(old);
      }
      this.stage.preview.add(cellsPreview(cells));
      this.previewCells = cells.cells.length;
    }
    this.stage.requestRender();
  }

  fillKinds(): void {
    const kind = byId<HTMLSelectElement>("pattern-kind");
    kind.replaceChildren(...[...this.kinds.keys()].map((k) => new Option(k, k)));
    kind.value = this.kinds.has("clustered") ? "clustered" : (kind.options[0]?.value ?? "");
    renderFields(byId("pattern-fields"), this.kinds.get(kind.value) ?? []);
  }

  async loadVariantSets(): Promise<void> {
    await this.app.loadVariantSets();
    const list = byId<HTMLSelectElement>("vset");
    list.replaceChildren(
      ...this.app.variantSets.map((s) => new Option(`${s.id.slice(0, 13)} · ${s.count} variants`, s.id)),
    );
    if (this.app.variantSet !== null) list.value = this.app.variantSet;
    this.app.showSites(byId<HTMLInputElement>("show-sites").checked);
  }

  // -- events -------------------------------------------------------------------------------

  bindStage(): void {
    const canvas = this.stage.canvas;
    let down: { x: number; y: number } | null = null;
    canvas.addEventListener("pointerdown", (e) => {
      down = { x: e.clientX, y: e.clientY };
    });
    canvas.addEventListener("pointerup", (e) => {
      if (down === null || Math.hypot(e.clientX - down.x, e.clientY - down.y) > CLICK_SLOP) return;
      down = null;
      const hit = this.stage.pick(e.clientX, e.clientY);
      if (hit !== null) void this.click(hit);
    });
    const stage = byId("stage");
    const drop = byId("drop");
    stage.addEventListener("dragover", (e) => {
      e.preventDefault();
      drop.hidden = false;
    });
    stage.addEventListener("dragleave", () => {
      drop.hidden = true;
    });
    stage.addEventListener("drop", (e) => {
      e.preventDefault();
      drop.hidden = true;
      const file = e.dataTransfer?.files[0];
      if (file !== undefined) void this.upload(file);
    });
  }

  async click(hit: Hit): Promise<void> {
    hideMessage();
    const mode = this.mode;
    if (mode === "inspect") {
      this.inspect(hit.piece);
      return;
    }
    await this.app.track(() => (mode === "swap" ? this.app.swap(hit) : this.app.fracture(hit, this.controls())));
  }

  inspect(piece: Piece | null): void {
    const box = byId("inspector");
    if (piece === null) {
      box.hidden = true;
      return;
    }
    const m = piece.meta;
    const bonds = (m["bonds"] as { fragment: string; area: number }[] | undefined) ?? [];
    box.replaceChildren();
    const title = document.createElement("h2");
    title.textContent = `fragment ${piece.id}`;
    const list = document.createElement("dl");
    fillList(list, [
      ["parent", String(m["parent_id"] ?? "")],
      ["cell", String(m["cell"] ?? "")],
      ["remainder", String(m["remainder"] ?? "")],
      ["triangles", String(m["triangles"] ?? "")],
      ["volume", num(m["volume"])],
      ["mass", num(m["mass"])],
      ["centre of mass", vec(piece.com)],
      ["inertia (principal)", piece.spec === null ? "" : vec(piece.spec.moments)],
      ["velocity", vec(piece.spawn.linearVelocity)],
      ["spin", vec(piece.spawn.angularVelocity)],
      ["collision shapes", String(piece.spec?.shapes.length ?? 0)],
      ["bonds", bonds.map((b) => `${b.fragment} (${num(b.area, 3)})`).join(", ")],
    ]);
    box.append(title, list);
    box.hidden = false;
  }

  async upload(file: File): Promise<void> {
    hideMessage();
    const job = byId("job");
    const bar = byId<HTMLProgressElement>("job-progress");
    const stage = byId("job-stage");
    const stem = file.name.replace(/\.[^.]*$/, "").replace(/[^A-Za-z0-9._-]+/g, "-").slice(0, 100);
    await this.app.track(async () => {
      job.hidden = false;
      bar.value = 0;
      stage.textContent = `uploading ${file.name}`;
      try {
        const started = await this.api.startUpload(file, stem);
        const done = await this.api.client.waitJob(started.id, {
          pollMs: 150,
          progress: (fraction, info) => {
            bar.value = fraction;
            stage.textContent = `${info.stage} ${Math.round(fraction * 100)} %`;
          },
        });
        await this.loadMeshes(String(done.result?.["mesh_id"]));
      } finally {
        job.hidden = true;
      }
    });
  }

  bindPanel(): void {
    const on = (id: string, event: string, handler: (target: HTMLInputElement) => void): void => {
      const element = byId<HTMLInputElement>(id);
      element.addEventListener(event, () => handler(element));
    };
    on("mesh", "change", (el) => void this.app.track(() => this.selectMesh(el.value)));
    on("upload", "change", (el) => {
      const file = el.files?.[0];
      if (file !== undefined) void this.upload(file);
      el.value = "";
    });
    on("show-hulls", "change", (el) => this.app.showHulls(el.checked));
    on("pattern", "change", () => void this.app.track(() => this.previewPattern()));
    on("preview-cells", "change", () => void this.app.track(() => this.previewPattern()));
    on("pattern-kind", "change", (el) => renderFields(byId("pattern-fields"), this.kinds.get(el.value) ?? []));
    on("create-pattern", "click", () => void this.app.track(() => this.createPattern()));
    on("play", "click", () => this.app.setPlaying(!this.app.playing));
    on("step", "click", () => {
      this.app.setPlaying(false);
      this.app.step(1);
    });
    on("reset", "click", () => this.app.reset());
    on("restore", "click", () => this.app.restoreMesh());
    on("gravity", "change", (el) => this.app.physics.setGravity(el.checked));
    on("draw-shapes", "change", (el) => this.app.setDrawShapes(el.checked));
    on("explode", "input", (el) => this.app.setExplode(Number(el.value)));
    on("highlight-interior", "change", (el) => this.app.setHighlightInterior(el.checked));
    on("vset", "change", (el) => {
      this.app.variantSet = el.value;
      this.app.showSites(byId<HTMLInputElement>("show-sites").checked);
    });
    on("show-sites", "change", (el) => this.app.showSites(el.checked));
    on("build-vset", "click", () => void this.app.track(() => this.buildVariantSet()));
    for (const radio of document.querySelectorAll<HTMLInputElement>('input[name="mode"]')) {
      radio.addEventListener("change", () => {
        if (this.mode !== "swap") return;
        byId<HTMLDetailsElement>("swap-panel").open = true;
        void this.app.track(() => this.loadVariantSets());
      });
    }
  }

  async createPattern(): Promise<void> {
    const kind = byId<HTMLSelectElement>("pattern-kind").value;
    const params = readFields(kind, byId("pattern-fields"));
    const created = await this.api.client.createPattern(params as unknown as PatternParams);
    await this.loadPatterns(created.id);
  }

  async buildVariantSet(): Promise<void> {
    const mesh = this.app.mesh;
    if (mesh === null) return;
    const result = byId("swap-result");
    const count = Number.parseInt(byId<HTMLInputElement>("vset-count").value || "8", 10);
    const seed = Number.parseInt(byId<HTMLInputElement>("vset-seed").value || "0", 10);
    const c = this.controls();
    const job = await this.api.client.startVariants(mesh.id, c.pattern, count, {
      seed,
      ...(c.radius !== undefined && c.radius > 0 ? { radius: c.radius } : {}),
      ...(c.scale !== undefined && c.scale > 0 ? { scale: c.scale } : {}),
    });
    const done = await this.api.client.waitJob(job.id, {
      pollMs: 200,
      jobTimeoutMs: 1_800_000,
      progress: (fraction) => {
        result.textContent = `building ${count} variants… ${Math.round(fraction * 100)} %`;
      },
    });
    this.app.variantSet = String(done.result?.["set_id"]);
    await this.loadVariantSets();
    result.textContent = `set ${this.app.variantSet} ready: click the mesh to swap`;
  }

  // -- display ------------------------------------------------------------------------------

  refresh(): void {
    const app = this.app;
    byId("play").textContent = app.playing ? "pause" : "play";
    byId("sim-time").textContent = app.pieces.length > 0 ? `t = ${app.physics.time.toFixed(2)} s` : "";
    const s = app.lastStream;
    const parts: string[] = [];
    if (app.pieces.length > 0) parts.push(`${app.pieces.length} fragments in the scene`);
    if (s !== null) {
      const server = s.trailer.timings ?? {};
      const ms = (v: number | null | undefined): string => (v === null || v === undefined ? "–" : `${Math.round(v)} ms`);
      parts.push(
        `last fracture: ${s.trailer.fragments} fragments, first ${ms(s.firstMs)}, last ${ms(s.lastMs)}, ` +
          `${(s.bytes / 1024).toFixed(1)} KiB` +
          (s.trailer.cached === true
            ? " (cached)"
            : ` (server ${ms((server["first_fragment"] ?? NaN) * 1000)} / ${ms((server["last_fragment"] ?? NaN) * 1000)})`),
      );
    }
    byId("stats").textContent = parts.join(" · ");
    const swap = app.lastSwap;
    if (swap !== null) {
      byId("swap-result").textContent = `variant #${swap.index} (${swap.variant_id}), site ${num(swap.distance)} from the click`;
    }
  }
}

function materials(mesh: THREE.Mesh): THREE.MeshStandardMaterial[] {
  const m = mesh.material;
  return (Array.isArray(m) ? m : [m]) as THREE.MeshStandardMaterial[];
}

/** Meshes under `root` for which `test` holds. */
function count(root: THREE.Object3D, test: (mesh: THREE.Mesh) => boolean): number {
  let n = 0;
  root.traverse((o) => {
    if ((o as THREE.Mesh).isMesh && test(o as THREE.Mesh)) n += 1;
  });
  return n;
}

/** The centres of the triangles of the meshes under `root` (world frame). */
function surfacePoints(root: THREE.Object3D): THREE.Vector3[] {
  root.updateMatrixWorld(true);
  const points: THREE.Vector3[] = [];
  root.traverse((o) => {
    const mesh = o as THREE.Mesh;
    if (!mesh.isMesh || !mesh.layers.isEnabled(0)) return;
    const position = mesh.geometry.getAttribute("position");
    const index = mesh.geometry.getIndex();
    const count = index === null ? position.count : index.count;
    const corner = (k: number): THREE.Vector3 =>
      new THREE.Vector3().fromBufferAttribute(position, index === null ? k : index.getX(k));
    for (let k = 0; k + 2 < count; k += 3) {
      points.push(corner(k).add(corner(k + 1)).add(corner(k + 2)).divideScalar(3).applyMatrix4(mesh.matrixWorld));
    }
  });
  return points;
}

function isHighlighted(mesh: THREE.Mesh): boolean {
  return materials(mesh).every((m) => m.color.getHex() === INTERIOR_HIGHLIGHT.getHex());
}

/** What the browser tests read and drive (no waiting on timings). */
function installHook(page: Page): void {
  const world = (piece: Piece): THREE.Box3 => {
    piece.group.updateMatrixWorld(true);
    return new THREE.Box3().setFromObject(piece.group, true);
  };
  const hook = {
    get ready(): boolean {
      return page.ready && page.app !== undefined && page.app.busy === 0;
    },
    stepSeconds: STEP_SECONDS,
    state: () => ({
      ready: page.ready,
      busy: page.app.busy,
      mesh: page.app.mesh?.id ?? null,
      meshVisible: page.stage.meshGroup.visible,
      playing: page.app.playing,
      time: page.app.physics.time,
      fragments: page.app.pieces.length,
      fragmentMeshes: page.stage.pieceGroup.children.filter((c) => c.userData["cleavePiece"] !== undefined).length,
      bodies: page.app.pieces.filter((p) => p.body !== null).length,
      shapes: page.app.pieces.reduce((n, p) => n + (p.spec?.shapes.length ?? 0), 0),
      sites: page.app.siteCount,
      hullLines: page.app.hullLines.visible && page.stage.meshGroup.visible ? page.app.hullLines.children.length : 0,
      shapeLines: page.app.pieces.reduce((n, p) => n + (p.shapeLines?.visible === true ? p.shapeLines.children.length : 0), 0),
      interiorMeshes: count(page.stage.pieceGroup, (m) => m.userData["interior"] === true),
      highlighted: count(page.stage.pieceGroup, (m) => m.userData["interior"] === true && isHighlighted(m)),
      textured: {
        mesh: count(page.stage.meshGroup, (m) => materials(m).some((x) => x.map !== null)),
        fragments: count(page.stage.pieceGroup, (m) => materials(m).some((x) => x.map !== null)),
      },
      previewCells: page.previewCells,
      variantSet: page.app.variantSet,
      floorY: page.app.floorY,
      size: page.app.size,
      stream: page.app.lastStream === null ? null : { ...page.app.lastStream },
      swap: page.app.lastSwap,
      error: page.app.lastError,
    }),
    pause: () => page.app.setPlaying(false),
    play: () => page.app.setPlaying(true),
    step: (count: number) => page.app.step(count),
    reset: () => page.app.reset(),
    fragments: () =>
      page.app.pieces.map((piece) => {
        const { position } = piece.pose();
        const box = world(piece);
        return {
          id: piece.id,
          parent: String(piece.meta["parent_id"] ?? ""),
          com: position.toArray(),
          centre: box.getCenter(new THREE.Vector3()).toArray(),
          minY: box.min.y,
          maxY: box.max.y,
          shapes: piece.spec?.shapes.length ?? 0,
        };
      }),
    /**
     * A page point where a click hits the whole mesh (`id` omitted: its centre when that
     * hits, as on a convex mesh) or fragment `id`: the centre of its box, else the first
     * of its triangles' centres that a click there would hit.
     */
    pagePoint: (id?: string) => {
      const piece = id === undefined ? undefined : page.app.pieces.find((p) => p.id === id);
      const root = piece === undefined ? page.stage.meshGroup : piece.group;
      const hits = (at: { x: number; y: number }): boolean => {
        const hit = page.stage.pick(at.x, at.y);
        return hit !== null && (piece === undefined ? hit.piece === null : hit.piece === piece);
      };
      const centre = piece === undefined ? page.app.bounds.getCenter(new THREE.Vector3()) : world(piece).getCenter(new THREE.Vector3());
      const first = page.stage.toPage(centre);
      if (hits(first)) return first;
      return surfacePoints(root).map((p) => page.stage.toPage(p)).find(hits) ?? first;
    },
    setMode: (mode: Mode) => {
      const radio = document.querySelector<HTMLInputElement>(`input[name="mode"][value="${mode}"]`);
      if (radio === null) throw new Error(`no click mode ${mode}`);
      radio.checked = true;
      radio.dispatchEvent(new Event("change"));
    },
    /** Fragment `id`'s rigid body as read from its FRAG metadata and from its own GLB. */
    bodies: async (id: string) => {
      const piece = page.app.pieces.find((p) => p.id === id);
      const node = piece?.gltf?.scene.children[0];
      if (piece === undefined || piece.gltf === null || node === undefined) return null;
      const describeBody = (spec: BodySpec | null) =>
        spec === null
          ? null
          : {
              mass: spec.mass,
              com: spec.com,
              inertia: tensorOf(spec),
              linearVelocity: spec.linearVelocity,
              angularVelocity: spec.angularVelocity,
              shapes: spec.shapes.map((shape) => Array.from(shape.points)),
            };
      const eigen = principal((piece.meta["inertia"] as number[][] | undefined) ?? []);
      return {
        frame: describeBody(bodyFromMeta(piece.meta)),
        glb: describeBody(await bodyFromNode(piece.gltf, node)),
        tensor: piece.meta["inertia"] ?? null,
        eigen: { moments: eigen.moments, inertia: tensorOf({ ...piece.spec!, ...eigen }) },
      };
    },
    render: () => page.stage.render(),
    /** Hide (or show again) the mesh, the fragments and their helpers: what is left is the
     * floor and the background, for telling the objects' pixels apart in a screenshot. */
    showObjects: (on: boolean) => {
      for (const group of [page.stage.meshGroup, page.stage.pieceGroup, page.app.sites]) {
        if (!on) group.userData["shown"] = group.visible;
        group.visible = on ? (group.userData["shown"] as boolean | undefined) ?? true : false;
      }
      page.stage.render();
    },
  };
  (window as unknown as { cleaveViewer: typeof hook }).cleaveViewer = hook;
}

try {
  const page = new Page();
  installHook(page);
  void page.boot();
} catch (error) {
  // No WebGL, say: the page still says what went wrong.
  showMessage({ title: "The 3D view cannot start", detail: describe(error).detail });
}
