/**
 * The viewer's state and actions: the selected mesh (drawn from its prepared artifact),
 * the fragments in the scene and their rigid bodies, fracture by click (streamed), repeated
 * fracture, swap variants, and the physics loop.
 */

import {
  Api,
  ApiError,
  describe,
  type Fragment,
  type MeshInfo,
  type Message,
  type StreamStats,
  type SwapAnswer,
  type VariantSetInfo,
} from "./api.js";
import type { Vec3 } from "./bodies.js";
import { parsePreparedMesh, type PreparedMesh } from "./cmesh.js";
import { showMessage } from "./dom.js";
import { Physics, STEP_SECONDS, type Pose } from "./physics.js";
import { HELPER_LAYER, Piece, childPose, disposeObject, edgesOf, pieceFromFrame, piecesFromGlb } from "./pieces.js";
import type { Hit, Stage } from "./stage.js";
import { surfaceMesh } from "./surface.js";
import { THREE } from "./vendor.js";

/** What the last fracture stream did (for the stats line and the test hook). */
export interface StreamReport extends StreamStats {
  /** The mesh or fragment that was fractured. */
  source: string;
}

/** The fracture controls' values, read when a click fractures. */
export interface FractureControls {
  pattern: string;
  seed: number;
  radius?: number;
  scale?: number;
  speed?: number;
}

const MAX_STEPS_PER_FRAME = 4;

export class App {
  readonly physics = new Physics();
  mesh: MeshInfo | null = null;
  prepared: PreparedMesh | null = null;
  pieces: Piece[] = [];
  playing = true;
  busy = 0;
  explode = 0;
  highlightInterior = false;
  drawShapes = false;
  lastStream: StreamReport | null = null;
  lastSwap: SwapAnswer | null = null;
  lastError: Message | null = null;
  variantSets: VariantSetInfo[] = [];
  variantSet: string | null = null;
  readonly bounds = new THREE.Box3();
  readonly hullLines = new THREE.Group();
  readonly sites = new THREE.Group();
  private meshObject: THREE.Mesh | null = null;
  private lastFrame: number | null = null;
  private pending = 0;
  /** Called whenever the fragments or the stream figures change. */
  onChange: () => void = () => {};

  constructor(
    readonly api: Api,
    readonly stage: Stage,
  ) {
    this.hullLines.visible = false;
    this.stage.meshGroup.add(this.hullLines);
    this.stage.scene.add(this.sites);
    this.stage.animate = (now) => this.tick(now);
  }

  /** Run `work`, counting it as busy, and show its failure as a message. */
  async track<T>(work: () => Promise<T>): Promise<T | undefined> {
    this.busy += 1;
    this.onChange();
    try {
      return await work();
    } catch (error) {
      this.fail(error);
      return undefined;
    } finally {
      this.busy -= 1;
      this.onChange();
    }
  }

  fail(error: unknown): void {
    this.lastError = describe(error);
    showMessage(this.lastError);
  }

  get floorY(): number {
    return this.bounds.isEmpty() ? 0 : this.bounds.min.y;
  }

  get size(): number {
    return this.bounds.isEmpty() ? 1 : this.bounds.getSize(new THREE.Vector3()).length();
  }

  // -- the mesh ---------------------------------------------------------------------------

  /** Show mesh `id` whole: its prepared surface, its decomposition, a floor under it. */
  async selectMesh(id: string): Promise<void> {
    const info = await this.api.client.getMesh(id);
    const prepared = parsePreparedMesh((await this.api.client.downloadMesh(info.id)).slice().buffer);
    this.clearPieces();
    this.mesh = info;
    this.prepared = prepared;
    this.variantSets = [];
    this.variantSet = null;
    this.lastSwap = null;
    this.showSites(false);
    if (this.meshObject !== null) {
      this.stage.meshGroup.remove(this.meshObject);
      disposeObject(this.meshObject);
    }
    this.meshObject = await surfaceMesh(prepared);
    this.stage.meshGroup.add(this.meshObject);
    disposeObject(this.hullLines);
    this.hullLines.clear();
    for (const hull of prepared.hulls) {
      const lines = new THREE.LineSegments(
        edgesOf(hull.vertices, hull.triangles),
        new THREE.LineBasicMaterial({ color: 0x52d1ff }),
      );
      lines.layers.set(HELPER_LAYER);
      this.hullLines.add(lines);
    }
    const [lo, hi] = info.bounds as [Vec3, Vec3];
    this.bounds.set(new THREE.Vector3(...lo), new THREE.Vector3(...hi));
    this.physics.setFloor(this.floorY, this.size);
    this.stage.meshGroup.visible = true;
    this.stage.frameBounds(this.bounds, this.floorY);
    this.onChange();
  }

  showHulls(on: boolean): void {
    this.hullLines.visible = on;
    this.stage.requestRender();
  }

  /** Back to the whole mesh: every fragment removed. */
  restoreMesh(): void {
    this.clearPieces();
    this.stage.meshGroup.visible = this.mesh !== null;
    this.stage.requestRender();
    this.onChange();
  }

  // -- fragments ----------------------------------------------------------------------------

  private addPiece(piece: Piece, pose: Pose): void {
    piece.spawn = pose;
    const radius = Math.cbrt((3 * Math.max(Number(piece.meta["volume"]) || 0, 1e-12)) / (4 * Math.PI));
    piece.body = piece.spec === null ? null : this.physics.add(piece.spec, pose, radius);
    const centre = this.bounds.getCenter(new THREE.Vector3());
    piece.explodeDirection.set(...pose.position).sub(centre);
    piece.highlightInterior(this.highlightInterior);
    piece.showShapes(this.drawShapes);
    piece.sync(this.explode);
    this.pieces.push(piece);
    this.stage.pieceGroup.add(piece.group);
    this.stage.meshGroup.visible = false;
    this.stage.requestRender();
    this.stage.schedule();
    this.onChange();
  }

  private removePiece(piece: Piece): void {
    if (piece.body !== null) this.physics.remove(piece.body);
    piece.body = null;
    this.stage.pieceGroup.remove(piece.group);
    piece.dispose();
    this.pieces = this.pieces.filter((p) => p !== piece);
  }

  clearPieces(): void {
    for (const piece of [...this.pieces]) this.removePiece(piece);
    this.physics.time = 0;
  }

  syncAll(): void {
    for (const piece of this.pieces) piece.sync(this.explode);
    this.stage.requestRender();
  }

  // -- fracture -----------------------------------------------------------------------------

  private request(hit: Hit, controls: FractureControls): Record<string, unknown> {
    const body: Record<string, unknown> = {
      pattern: controls.pattern,
      impact: hit.impact.toArray(),
      direction: hit.direction.toArray(),
      seed: controls.seed,
    };
    if (controls.radius !== undefined && controls.radius > 0) body["radius"] = controls.radius;
    if (controls.scale !== undefined && controls.scale > 0) body["scale"] = controls.scale;
    if (controls.speed !== undefined) body["options"] = { speed: controls.speed };
    return body;
  }

  /**
   * Fracture what `hit` hit: the whole mesh, or (repeated fracture) one fragment, whose
   * children then start where the fragment was, moving as it moved. Fragments appear as
   * their frames arrive.
   */
  async fracture(hit: Hit, controls: FractureControls): Promise<void> {
    if (this.mesh === null) return;
    const parent = hit.piece;
    const source = parent === null ? this.mesh.id : parent.id;
    const path = parent === null ? `/v1/meshes/${source}/fracture` : `/v1/fragments/${source}/fracture`;
    let chain = Promise.resolve();
    let removed = false;
    let snapshot: Piece | null = null;
    const onFragment = (fragment: Fragment): void => {
      this.pending += 1;
      // Parse at once (image decoding runs in parallel); add in stream order.
      const parsed = pieceFromFrame(fragment.meta, fragment.glb);
      parsed.catch(() => {});
      chain = chain.then(async () => {
        const piece = await parsed;
        if (parent === null) {
          if (!removed) this.clearPieces();
          removed = true;
          this.addPiece(piece, piece.spawn);
        } else {
          snapshot ??= frozen(parent);
          if (!removed) this.removePiece(parent);
          removed = true;
          this.addPiece(piece, childPose(snapshot, piece));
        }
        this.pending -= 1;
      });
    };
    try {
      const stats = await this.api.fracture(path, this.request(hit, controls), onFragment);
      await chain;
      this.lastStream = { ...stats, source };
    } finally {
      await chain.catch(() => {});
      this.pending = 0;
      this.onChange();
    }
  }

  // -- swap variants ------------------------------------------------------------------------

  async loadVariantSets(): Promise<void> {
    if (this.mesh === null) return;
    try {
      const list = await this.api.client.listVariants(this.mesh.id);
      this.variantSets = list.sets;
      if (this.variantSet === null || !list.sets.some((s) => s.id === this.variantSet)) {
        this.variantSet = list.current;
      }
    } catch (error) {
      if (!(error instanceof ApiError && error.status === 404)) throw error;
      this.variantSets = [];
      this.variantSet = null;
    }
    this.onChange();
  }

  currentSet(): VariantSetInfo | null {
    return this.variantSets.find((s) => s.id === this.variantSet) ?? null;
  }

  /** Show (or hide) the current set's impact sites on the mesh: a dot and its inward normal. */
  showSites(on: boolean): void {
    disposeObject(this.sites);
    this.sites.clear();
    const set = this.currentSet();
    if (on && set !== null) {
      const radius = this.size * 0.012;
      const dots = new THREE.InstancedMesh(
        new THREE.SphereGeometry(radius, 12, 8),
        new THREE.MeshBasicMaterial({ color: 0x5cff9d }),
        set.variants.length,
      );
      const normals: number[] = [];
      set.variants.forEach((variant, index) => {
        const site = new THREE.Vector3(...(variant.site as Vec3));
        dots.setMatrixAt(index, new THREE.Matrix4().makeTranslation(site));
        const end = site.clone().addScaledVector(new THREE.Vector3(...(variant.normal as Vec3)), -this.size * 0.06);
        normals.push(site.x, site.y, site.z, end.x, end.y, end.z);
      });
      dots.layers.set(HELPER_LAYER);
      const lines = new THREE.LineSegments(
        new THREE.BufferGeometry().setAttribute("position", new THREE.Float32BufferAttribute(normals, 3)),
        new THREE.LineBasicMaterial({ color: 0x5cff9d }),
      );
      lines.layers.set(HELPER_LAYER);
      this.sites.add(dots, lines);
    }
    this.stage.requestRender();
    this.onChange();
  }

  get siteCount(): number {
    const dots = this.sites.children[0] as THREE.InstancedMesh | undefined;
    return dots?.count ?? 0;
  }

  /** Swap in the variant whose site is nearest to the hit (the swap endpoint). */
  async swap(hit: Hit): Promise<void> {
    if (this.mesh === null) return;
    const options = this.variantSet === null ? { direction: vec3(hit.direction) } : { direction: vec3(hit.direction), setId: this.variantSet };
    const answer = await this.api.client.swap(this.mesh.id, vec3(hit.impact), options);
    const glb = await this.api.client.downloadVariant(answer.variant_id);
    const pieces = await piecesFromGlb(glb);
    this.clearPieces();
    for (const piece of pieces) this.addPiece(piece, piece.spawn);
    this.lastSwap = answer;
    this.onChange();
  }

  // -- physics ------------------------------------------------------------------------------

  setPlaying(on: boolean): void {
    this.playing = on;
    this.lastFrame = null;
    this.stage.schedule();
    this.onChange();
  }

  step(count: number): void {
    this.physics.step(count);
    this.syncAll();
    this.onChange();
  }

  /** Every fragment back to where and how it started. */
  reset(): void {
    for (const piece of this.pieces) {
      if (piece.body !== null) this.physics.restore(piece.body, piece.spawn);
    }
    this.physics.time = 0;
    this.syncAll();
    this.onChange();
  }

  private tick(now: number): boolean {
    if (!this.playing || this.pieces.length === 0 || this.pending > 0) {
      this.lastFrame = null;
      return false;
    }
    const elapsed = this.lastFrame === null ? STEP_SECONDS : (now - this.lastFrame) / 1000;
    this.lastFrame = now;
    const steps = Math.min(MAX_STEPS_PER_FRAME, Math.max(1, Math.round(elapsed / STEP_SECONDS)));
    this.physics.step(steps);
    for (const piece of this.pieces) piece.sync(this.explode);
    this.onChange();
    return true;
  }

  setExplode(amount: number): void {
    this.explode = amount;
    this.syncAll();
  }

  setHighlightInterior(on: boolean): void {
    this.highlightInterior = on;
    for (const piece of this.pieces) piece.highlightInterior(on);
    this.stage.requestRender();
  }

  setDrawShapes(on: boolean): void {
    this.drawShapes = on;
    for (const piece of this.pieces) piece.showShapes(on);
    this.stage.requestRender();
  }
}

function vec3(v: THREE.Vector3): [number, number, number] {
  return [v.x, v.y, v.z];
}

/** A stand-in for `piece` frozen at its current pose and velocities (its body is removed). */
function frozen(piece: Piece): Piece {
  const { position, rotation } = piece.pose();
  const [lin, ang] = piece.velocity();
  const copy = new Piece(piece.id, piece.meta, piece.spec, new THREE.Group());
  copy.spawn = {
    position: [position.x, position.y, position.z],
    rotation: [rotation.x, rotation.y, rotation.z, rotation.w],
    linearVelocity: [lin.x, lin.y, lin.z],
    angularVelocity: [ang.x, ang.y, ang.z],
  };
  return copy;
}
