// The part of three.js the viewer (tamp_core/viz/viewer.js) uses, as one script that sets
// window.THREE: esbuild bundles it with the pinned three of package-lock.json at install time.
import * as THREE from "three";
import { OrbitControls } from "three/addons/controls/OrbitControls.js";

window.THREE = { ...THREE, OrbitControls };
