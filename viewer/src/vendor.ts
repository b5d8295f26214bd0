/**
 * The third-party code, bundled once into `vendor.js` (it changes only with the pins in
 * package-lock.json); the app imports everything of three.js and Rapier from here.
 */
export * as THREE from "three";
export { OrbitControls } from "three/addons/controls/OrbitControls.js";
export { GLTFLoader, type GLTF } from "three/addons/loaders/GLTFLoader.js";
export * as RAPIER from "@dimforge/rapier3d-compat";
