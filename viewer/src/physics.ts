/**
 * The rigid-body simulation (Rapier, WASM): one dynamic body per fragment, built from
 * Cleave's numbers alone — mass, principal inertia and its axes, centre of mass, initial
 * velocities, and one convex collider per shape (any number; the colliders carry no
 * density of their own, so the body's mass properties are exactly Cleave's) — on a fixed
 * floor, under gravity, advanced in fixed steps.
 */

import { RAPIER } from "./vendor.js";
import type { BodySpec, Quat, Vec3 } from "./bodies.js";

export const STEP_SECONDS = 1 / 60;
export const GRAVITY = 9.81;

/** Where a body starts: its centre of mass, orientation and velocities (world frame). */
export interface Pose {
  position: Vec3;
  rotation: Quat;
  linearVelocity: Vec3;
  angularVelocity: Vec3;
}

const xyz = (v: Vec3): { x: number; y: number; z: number } => ({ x: v[0], y: v[1], z: v[2] });
const xyzw = (q: Quat): { x: number; y: number; z: number; w: number } => ({ x: q[0], y: q[1], z: q[2], w: q[3] });

let ready: Promise<void> | null = null;

/** Load Rapier's WASM module (once). */
export function initPhysics(): Promise<void> {
  ready ??= RAPIER.init();
  return ready;
}

export class Physics {
  readonly world: RAPIER.World;
  private floor: RAPIER.RigidBody | null = null;
  /** Simulated time since the last reset, in seconds. */
  time = 0;

  constructor() {
    this.world = new RAPIER.World({ x: 0, y: -GRAVITY, z: 0 });
    this.world.timestep = STEP_SECONDS;
  }

  /** A floor whose top face is at height `y`, `size` wide (a thick slab: nothing tunnels). */
  setFloor(y: number, size: number): void {
    if (this.floor !== null) this.world.removeRigidBody(this.floor);
    const half = Math.max(size, 1e-3);
    this.floor = this.world.createRigidBody(RAPIER.RigidBodyDesc.fixed().setTranslation(0, y - half, 0));
    this.world.createCollider(
      RAPIER.ColliderDesc.cuboid(50 * half, half, 50 * half).setFriction(0.8).setRestitution(0.1),
      this.floor,
    );
  }

  setGravity(on: boolean): void {
    this.world.gravity = { x: 0, y: on ? -GRAVITY : 0, z: 0 };
  }

  /** A dynamic body for `spec`, placed and moving as `pose` says; `null` if it has no mass. */
  add(spec: BodySpec, pose: Pose, fallbackRadius: number): RAPIER.RigidBody | null {
    if (!(spec.mass > 0)) return null;
    const top = Math.max(...spec.moments, 0);
    const moments = spec.moments.map((m) => Math.max(m, 1e-9 * top, 1e-12)) as Vec3;
    const desc = RAPIER.RigidBodyDesc.dynamic()
      .setTranslation(...pose.position)
      .setRotation(xyzw(pose.rotation))
      .setLinvel(...pose.linearVelocity)
      .setAngvel(xyz(pose.angularVelocity))
      .setAdditionalMassProperties(spec.mass, { x: 0, y: 0, z: 0 }, xyz(moments), xyzw(spec.frame))
      .setCcdEnabled(true);
    const body = this.world.createRigidBody(desc);
    let colliders = 0;
    for (const shape of spec.shapes) {
      const collider = RAPIER.ColliderDesc.convexHull(shape.points);
      if (collider === null) continue;
      this.world.createCollider(collider.setDensity(0).setFriction(0.7).setRestitution(0.1), body);
      colliders += 1;
    }
    if (colliders === 0) {
      // No usable shape: a ball of the fragment's size keeps it from falling through.
      this.world.createCollider(RAPIER.ColliderDesc.ball(fallbackRadius).setDensity(0), body);
    }
    return body;
  }

  remove(body: RAPIER.RigidBody): void {
    this.world.removeRigidBody(body);
  }

  /** Put `body` back where and how it started. */
  restore(body: RAPIER.RigidBody, pose: Pose): void {
    body.setTranslation(xyz(pose.position), true);
    body.setRotation(xyzw(pose.rotation), true);
    body.setLinvel(xyz(pose.linearVelocity), true);
    body.setAngvel(xyz(pose.angularVelocity), true);
  }

  step(count: number): void {
    for (let i = 0; i < count; i += 1) {
      this.world.step();
      this.time += STEP_SECONDS;
    }
  }
}
