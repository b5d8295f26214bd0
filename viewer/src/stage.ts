/**
 * The 3D view: renderer, camera and orbit controls, lights, the floor, picking, and an
 * inset viewport for the pattern preview. It renders on demand (a change, a physics step),
 * so an idle page costs no CPU.
 */

import { HELPER_LAYER, Piece } from "./pieces.js";
import { OrbitControls, THREE } from "./vendor.js";

/** A hit on the mesh or a fragment: the point and the outward normal, world and local. */
export interface Hit {
  piece: Piece | null;
  point: THREE.Vector3;
  normal: THREE.Vector3;
  /** The point and the inward normal in the mesh frame (what a fracture request takes). */
  impact: THREE.Vector3;
  direction: THREE.Vector3;
}

const BACKGROUND = 0x1d2127;
const INSET = 0.34;

export class Stage {
  readonly renderer: THREE.WebGLRenderer;
  readonly scene = new THREE.Scene();
  readonly camera = new THREE.PerspectiveCamera(40, 1, 0.01, 1000);
  readonly controls: OrbitControls;
  /** The intact mesh and its helpers (decomposition hulls, variant sites). */
  readonly meshGroup = new THREE.Group();
  readonly pieceGroup = new THREE.Group();
  readonly floor: THREE.Mesh;
  readonly preview = new THREE.Scene();
  readonly previewCamera = new THREE.PerspectiveCamera(35, 1, 0.01, 100);
  previewVisible = false;
  private dirty = true;
  private frame: number | null = null;
  /** Called on each animation frame while it returns true (the physics loop). */
  animate: ((now: number) => boolean) | null = null;

  constructor(readonly canvas: HTMLCanvasElement) {
    this.renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(Math.min(window.devicePixelRatio, 2));
    this.renderer.autoClear = false;
    this.renderer.setClearColor(BACKGROUND);
    this.camera.layers.enable(HELPER_LAYER);
    this.previewCamera.layers.enable(HELPER_LAYER);
    this.controls = new OrbitControls(this.camera, canvas);
    this.controls.addEventListener("change", () => this.requestRender());
    const hemi = new THREE.HemisphereLight(0xe8f0ff, 0x404040, 1.4);
    const sun = new THREE.DirectionalLight(0xffffff, 2.2);
    sun.position.set(3, 6, 4);
    this.scene.add(hemi, sun, this.meshGroup, this.pieceGroup);
    this.floor = new THREE.Mesh(
      new THREE.PlaneGeometry(1, 1).rotateX(-Math.PI / 2),
      new THREE.MeshStandardMaterial({ color: 0x3a4049, roughness: 1, metalness: 0 }),
    );
    this.floor.layers.set(HELPER_LAYER);
    this.scene.add(this.floor);
    this.preview.add(new THREE.HemisphereLight(0xffffff, 0x505050, 1.6));
    const key = new THREE.DirectionalLight(0xffffff, 1.6);
    key.position.set(2, 3, 4);
    this.preview.add(key);
    this.previewCamera.position.set(3.6, 2.8, -4.8);
    this.previewCamera.lookAt(0, 0, 0);
    new ResizeObserver(() => this.resize()).observe(canvas);
    this.resize();
  }

  /** Frame `box` (the mesh bounds) and put the floor under it. */
  frameBounds(box: THREE.Box3, floorY: number): void {
    const centre = box.getCenter(new THREE.Vector3());
    const radius = Math.max(box.getSize(new THREE.Vector3()).length() / 2, 1e-6);
    const distance = radius / Math.sin(THREE.MathUtils.degToRad(this.camera.fov / 2)) * 1.25;
    const direction = new THREE.Vector3(0.55, 0.6, 1).normalize();
    this.camera.position.copy(centre).addScaledVector(direction, distance);
    this.camera.near = distance / 100;
    this.camera.far = distance * 400;
    this.camera.updateProjectionMatrix();
    this.controls.target.copy(centre);
    this.controls.update();
    this.floor.scale.set(radius * 200, 1, radius * 200);
    this.floor.position.set(centre.x, floorY - radius * 1e-3, centre.z);
    this.requestRender();
  }

  resize(): void {
    const width = Math.max(this.canvas.clientWidth, 1);
    const height = Math.max(this.canvas.clientHeight, 1);
    this.renderer.setSize(width, height, false);
    this.camera.aspect = width / height;
    this.camera.updateProjectionMatrix();
    this.requestRender();
  }

  requestRender(): void {
    this.dirty = true;
    this.schedule();
  }

  /** Keep animation frames coming while `animate` asks for them. */
  schedule(): void {
    if (this.frame !== null) return;
    this.frame = requestAnimationFrame((now) => {
      this.frame = null;
      const more = this.animate?.(now) ?? false;
      if (more) this.dirty = true;
      if (this.dirty) this.render();
      if (more) this.schedule();
    });
  }

  render(): void {
    this.dirty = false;
    const size = this.renderer.getSize(new THREE.Vector2());
    this.renderer.setScissorTest(false);
    this.renderer.setViewport(0, 0, size.x, size.y);
    this.renderer.clear();
    this.renderer.render(this.scene, this.camera);
    if (!this.previewVisible) return;
    const side = Math.round(Math.min(size.x, size.y) * INSET);
    const x = size.x - side - 8;
    this.renderer.setScissorTest(true);
    this.renderer.setScissor(x, 8, side, side);
    this.renderer.setViewport(x, 8, side, side);
    this.renderer.setClearColor(0x0f1216);
    this.renderer.clear();
    this.renderer.setClearColor(BACKGROUND);
    this.previewCamera.aspect = 1;
    this.previewCamera.updateProjectionMatrix();
    this.renderer.render(this.preview, this.previewCamera);
    this.renderer.setScissorTest(false);
  }

  /** The mesh or fragment under the page point (`clientX`, `clientY`), if any. */
  pick(clientX: number, clientY: number): Hit | null {
    const rect = this.canvas.getBoundingClientRect();
    const ndc = new THREE.Vector2(
      ((clientX - rect.left) / rect.width) * 2 - 1,
      -((clientY - rect.top) / rect.height) * 2 + 1,
    );
    this.scene.updateMatrixWorld();
    const raycaster = new THREE.Raycaster();
    raycaster.setFromCamera(ndc, this.camera);
    const targets = [this.meshGroup, this.pieceGroup].filter((g) => g.visible);
    const hit = raycaster.intersectObjects(targets, true).find((h) => h.face !== undefined && h.face !== null);
    if (hit === undefined) return null;
    let owner: THREE.Object3D | null = hit.object;
    while (owner !== null && owner.userData["cleavePiece"] === undefined && owner !== this.meshGroup) {
      owner = owner.parent;
    }
    const piece = (owner?.userData["cleavePiece"] as Piece | undefined) ?? null;
    const frame = piece?.group ?? this.meshGroup;
    const normal = hit.face!.normal.clone().transformDirection(hit.object.matrixWorld);
    if (normal.dot(raycaster.ray.direction) > 0) normal.negate();
    const toLocal = frame.matrixWorld.clone().invert();
    const impact = hit.point.clone().applyMatrix4(toLocal);
    const direction = normal.clone().negate().transformDirection(toLocal);
    return { piece, point: hit.point.clone(), normal, impact, direction };
  }

  /** Page coordinates of a world point (for the test hook's clicks). */
  toPage(point: THREE.Vector3): { x: number; y: number } {
    const rect = this.canvas.getBoundingClientRect();
    const ndc = point.clone().project(this.camera);
    return { x: rect.left + ((ndc.x + 1) / 2) * rect.width, y: rect.top + ((1 - ndc.y) / 2) * rect.height };
  }
}
