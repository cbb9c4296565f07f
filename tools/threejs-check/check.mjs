// three.js (npm `three`: its GLTFLoader and AnimationMixer) playing a GLB headless in Node, as a
// web page would: every clip played once, and at each time given the mixer's pose printed as
// JSON: each mesh's morphTargetInfluences by target name, each animated node's local transform.
// Usage: node check.mjs FILE.glb TIME... (seconds). Exits 1 on any load error.
// DynaFeX's GLBs hold no images (the face's look is vertex colours), so no DOM is needed.
import { readFileSync } from 'node:fs';
import * as THREE from 'three';
import { GLTFLoader } from 'three/examples/jsm/loaders/GLTFLoader.js';

const fail = (message) => {
  console.error(`three.js check: ${message}`);
  process.exit(1);
};

const [path, ...args] = process.argv.slice(2);
if (!path || args.length === 0) fail('usage: node check.mjs FILE.glb TIME...');
const times = args.map(Number);
if (times.some((t) => !Number.isFinite(t) || t < 0)) fail(`times must be seconds >= 0: ${args.join(' ')}`);

// Warnings three.js prints (a track bound to no node, target names ignored) are returned, not
// lost in stderr, so the caller can refuse them.
const warnings = [];
console.warn = (...parts) => warnings.push(parts.map(String).join(' '));

let bytes;
try {
  bytes = readFileSync(path);
} catch (e) {
  fail(`cannot read ${path}: ${e.message}`);
}
// GLTFLoader wants an ArrayBuffer of the file alone, not Node's pooled Buffer.
const buffer = bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength);
let gltf;
try {
  gltf = await new Promise((resolve, reject) => new GLTFLoader().parse(buffer, '', resolve, reject));
} catch (e) {
  fail(`GLTFLoader could not load ${path}: ${e?.message ?? e}`);
}
if (gltf.animations.length === 0) fail(`${path} has no animation to play`);

const mixer = new THREE.AnimationMixer(gltf.scene);
const actions = [];
const animated = new Map();
for (const clip of gltf.animations) {
  const action = mixer.clipAction(clip);
  actions.push(action);
  // Played once and held at its end, so a time at the clip's end does not wrap to its start.
  action.setLoop(THREE.LoopOnce, 1);
  action.clampWhenFinished = true;
  action.play();
  for (const track of clip.tracks) {
    const { nodeName, propertyName } = THREE.PropertyBinding.parseTrackName(track.name);
    const node = THREE.PropertyBinding.findNode(gltf.scene, nodeName);
    if (!node) fail(`track ${track.name} of clip ${clip.name} animates no node of the scene`);
    if (propertyName === 'morphTargetInfluences') continue;
    if (!animated.has(node.name)) animated.set(node.name, { node, properties: new Set() });
    animated.get(node.name).properties.add(propertyName);
  }
}

const meshes = [];
gltf.scene.traverse((o) => {
  if (o.isMesh && o.morphTargetInfluences && o.morphTargetInfluences.length > 0) meshes.push(o);
});

const frames = times.map((time) => {
  // Each time posed on its own: a clip played to its end stays paused there, so it is reset first.
  for (const action of actions) action.reset().play();
  mixer.setTime(time);
  gltf.scene.updateMatrixWorld(true);
  const weights = meshes.map((mesh) => {
    const byName = {};
    for (const [name, i] of Object.entries(mesh.morphTargetDictionary ?? {})) {
      byName[name] = mesh.morphTargetInfluences[i];
    }
    return { mesh: mesh.name, influences: byName, count: mesh.morphTargetInfluences.length };
  });
  const nodes = {};
  for (const [name, { node, properties }] of animated) {
    const entry = { quaternion: node.quaternion.toArray() };
    if (properties.has('position')) entry.position = node.position.toArray();
    if (properties.has('scale')) entry.scale = node.scale.toArray();
    entry.worldQuaternion = node.getWorldQuaternion(new THREE.Quaternion()).toArray();
    nodes[name] = entry;
  }
  return { time, meshes: weights, nodes };
});

console.log(
  JSON.stringify({
    three: THREE.REVISION,
    clips: gltf.animations.map((c) => ({ name: c.name, duration: c.duration, tracks: c.tracks.length })),
    warnings,
    frames,
  }),
);
