// The HTML viewer of tamp show --html: draws the scene data (tamp_core/viz/scene.py) with
// three.js (window.THREE, inlined before this script) and plays the plan.
//
// Frames: z is up, metres, z = 0 at the table top; an object's frame is at the centre of the
// bottom of its footprint, turned by theta about z. State k is the world after k actions.
// window.tampViewer exposes the state to tests and to the console (see the end of the file).
"use strict";
(function () {
  const T = window.THREE;
  const data = JSON.parse(document.getElementById("tamp-scene").textContent);
  const steps = data.steps;
  const last = steps.length - 1;
  const TWEEN_MS = 900; // one action without an arm
  const FRAME_MS = 40; // one arm frame
  const LIFT = 0.12; // how high the hand arcs between two actions without an arm

  // -- the renderer, camera and light -------------------------------------------------------
  const view = document.getElementById("view");
  let renderer;
  try {
    renderer = new T.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
  } catch (err) {
    const message = "This browser cannot draw the scene (no WebGL): " + err.message;
    document.getElementById("error").textContent = message;
    window.tampViewer = { ready: false, error: message };
    throw err;
  }
  renderer.setPixelRatio(window.devicePixelRatio || 1);
  view.appendChild(renderer.domElement);
  const scene = new T.Scene();
  scene.background = new T.Color(0xffffff);
  const camera = new T.PerspectiveCamera(40, 1, 0.01, 100);
  camera.up.set(0, 0, 1);
  scene.add(new T.HemisphereLight(0xffffff, 0x8a8170, 2.2));
  const sun = new T.DirectionalLight(0xffffff, 1.6);
  sun.position.set(1.5, -1.0, 3.0);
  scene.add(sun);

  // -- geometry helpers ---------------------------------------------------------------------
  function partGeometry(part, height) {
    const g =
      part.kind === "box"
        ? new T.BoxGeometry(part.size[0], part.size[1], height)
        : new T.CylinderGeometry(part.radius, part.radius, height, 40).rotateX(Math.PI / 2);
    return g;
  }

  function placed(g, x, y, z) {
    return g.translate(x, y, z);
  }

  function merged(geometries) {
    // One geometry with a group per part, so that an object is exactly one mesh.
    const out = new T.BufferGeometry();
    const parts = geometries.map((g) => (g.index ? g.toNonIndexed() : g));
    const names = ["position", "normal"];
    let offset = 0;
    for (const name of names) {
      const arrays = parts.map((g) => g.getAttribute(name).array);
      const total = arrays.reduce((n, a) => n + a.length, 0);
      const all = new Float32Array(total);
      let at = 0;
      for (const a of arrays) {
        all.set(a, at);
        at += a.length;
      }
      out.setAttribute(name, new T.BufferAttribute(all, 3));
    }
    parts.forEach((g, i) => {
      const n = g.getAttribute("position").count;
      out.addGroup(offset, n, i);
      offset += n;
    });
    return out;
  }

  function outline(geometry, colour) {
    return new T.LineSegments(
      new T.EdgesGeometry(geometry, 30),
      new T.LineBasicMaterial({ color: colour })
    );
  }

  function pose4(p) {
    // [x, y, z, theta] -> a matrix
    const m = new T.Matrix4().makeRotationZ(p[3]);
    m.setPosition(p[0], p[1], p[2]);
    return m;
  }

  function setPose(obj, p) {
    obj.position.set(p[0], p[1], p[2]);
    obj.rotation.set(0, 0, p[3]);
    obj.updateMatrixWorld(true);
  }

  // -- the table, the robot base, the goals -------------------------------------------------
  const t = data.table;
  const table = new T.Mesh(
    new T.BoxGeometry(t.size[0], t.size[1], t.thickness),
    new T.MeshStandardMaterial({ color: 0xf3eee2, roughness: 0.9 })
  );
  table.position.set(t.center[0], t.center[1], -t.thickness / 2);
  table.userData.kind = "table";
  scene.add(table);
  table.add(outline(table.geometry, 0xa89f8a));

  const objectsByName = {};
  for (const o of data.objects) objectsByName[o.name] = o;

  for (const goal of data.goals) {
    if (goal.kind === "region") {
      const [cx, cy, w, d] = goal.rect;
      const g = new T.BoxGeometry(w, d, 0.002);
      const edges = outline(g, goal.colour);
      edges.position.set(cx, cy, 0.001);
      edges.userData = { kind: "goal", object: goal.object };
      scene.add(edges);
      continue;
    }
    const o = objectsByName[goal.object];
    const group = new T.Group();
    for (const part of o.parts) {
      const g = placed(partGeometry(part, part.height), part.center[0], part.center[1], part.height / 2);
      const line = outline(g, part.colour);
      line.material = new T.LineDashedMaterial({ color: part.colour, dashSize: 0.01, gapSize: 0.006 });
      line.computeLineDistances();
      group.add(line);
    }
    group.userData = { kind: "goal", object: goal.object };
    setPose(group, goal.pose);
    scene.add(group);
  }

  const base = data.robot.base;
  const baseMark = new T.Mesh(
    new T.CylinderGeometry(0.06, 0.07, 0.02, 32).rotateX(Math.PI / 2),
    new T.MeshStandardMaterial({ color: 0x555555 })
  );
  baseMark.position.set(base[0], base[1], 0.01);
  baseMark.userData.kind = "robot-base";
  scene.add(baseMark);

  // -- the objects: one mesh each -----------------------------------------------------------
  const meshes = {};
  for (const o of data.objects) {
    const geoms = o.parts.map((p) => placed(partGeometry(p, p.height), p.center[0], p.center[1], p.height / 2));
    const materials = o.parts.map(
      (p) => new T.MeshStandardMaterial({ color: p.colour, roughness: 0.6, metalness: 0.0 })
    );
    const mesh = new T.Mesh(merged(geoms), materials);
    mesh.name = o.name;
    mesh.userData = { kind: "object", object: o.name };
    for (const g of geoms) mesh.add(outline(g, 0x222222));
    scene.add(mesh);
    meshes[o.name] = mesh;
  }

  // -- the hand (and the arm, when the plan has one) ----------------------------------------
  const hand = new T.Group();
  hand.userData.kind = "hand";
  for (const p of data.hand.primitives) {
    const h = data.hand.top - p.bottom;
    const g = placed(partGeometry(p, h), p.center[0], p.center[1], p.bottom + h / 2);
    const m = new T.Mesh(
      g,
      new T.MeshStandardMaterial({ color: p.colour, transparent: true, opacity: 0.55 })
    );
    m.userData.kind = "hand-primitive";
    m.add(outline(g, p.colour));
    hand.add(m);
  }
  scene.add(hand);

  const arm = data.arm;
  const links = [];
  if (arm) {
    const material = new T.MeshStandardMaterial({ color: 0x8d99a6, roughness: 0.5, metalness: 0.2 });
    for (let i = 0; i < arm.links.length; i++) {
      const joint = new T.Mesh(new T.SphereGeometry(0.035, 20, 12), material);
      joint.userData = { kind: "arm-joint", link: arm.links[i] };
      const bone = new T.Mesh(new T.CylinderGeometry(0.03, 0.03, 1, 20), material);
      bone.userData = { kind: "arm-link", link: arm.links[i] };
      scene.add(joint, bone);
      links.push({ joint, bone });
    }
  }

  function linkPosition(pose) {
    return new T.Vector3(pose[0], pose[1], pose[2]);
  }

  function linkMatrix(pose) {
    const q = new T.Quaternion(pose[4], pose[5], pose[6], pose[3]); // stored as w, x, y, z
    return new T.Matrix4().compose(linkPosition(pose), q, new T.Vector3(1, 1, 1));
  }

  const Y = new T.Vector3(0, 1, 0);
  function showArm(frame) {
    // a sphere at each link frame, a rod from its parent's: the arm's simple geometry
    for (let i = 0; i < links.length; i++) {
      const here = linkPosition(frame[i]);
      links[i].joint.position.copy(here);
      const parent = arm.parents[i];
      const rod = links[i].bone;
      const from = parent === null ? here : linkPosition(frame[parent]);
      const span = here.clone().sub(from);
      const length = span.length();
      rod.visible = length > 1e-4;
      if (rod.visible) {
        rod.position.copy(from).addScaledVector(span, 0.5);
        rod.quaternion.setFromUnitVectors(Y, span.normalize());
        rod.scale.set(1, length, 1);
      }
    }
    const tcp = linkMatrix(frame[arm.tcp]);
    hand.matrixAutoUpdate = false;
    hand.matrix.copy(tcp);
    hand.matrixWorldNeedsUpdate = true;
    hand.visible = true;
    return tcp;
  }

  function showHandAt(p) {
    hand.matrixAutoUpdate = false;
    hand.matrix.copy(pose4(p));
    hand.matrixWorldNeedsUpdate = true;
    hand.visible = true;
  }

  // -- the state: step k, or a fraction of the way through action k + 1 --------------------
  let current = 0;

  function showStep(k) {
    const s = steps[k];
    for (const name in s.poses) setPose(meshes[name], s.poses[name]);
    if (arm && k > 0) showArm(lastFrame(k - 1));
    else if (arm) showArm(arm.frames[0][0]);
    else if (s.action) showHandAt(s.action.hand);
    else hand.visible = false;
  }

  function lastFrame(action) {
    const frames = arm.frames[action];
    return frames[frames.length - 1];
  }

  function showBetween(k, u) {
    // the world on the way from state k to state k + 1 (0 <= u < 1)
    showStep(k);
    const next = steps[k + 1].action;
    const held = k > 0 && steps[k].action.kind === "grasp" ? steps[k].action.object : null;
    if (arm) {
      const frames = arm.frames[k];
      const tcp = showArm(frames[Math.min(frames.length - 1, Math.floor(u * frames.length))]);
      if (held) {
        const start = k > 0 ? lastFrame(k - 1) : arm.frames[0][0];
        const offset = linkMatrix(start[arm.tcp]).invert().multiply(pose4(steps[k].poses[held]));
        carry(held, tcp.clone().multiply(offset));
      }
      return;
    }
    const a = k > 0 ? steps[k].action.hand : next.hand;
    const b = next.hand;
    const lift = Math.sin(Math.PI * u) * LIFT;
    const p = [0, 1, 2, 3].map((i) => a[i] + (b[i] - a[i]) * u);
    const turn = Math.atan2(Math.sin(b[3] - a[3]), Math.cos(b[3] - a[3])); // the short way
    p[3] = a[3] + turn * u;
    p[2] += lift;
    showHandAt(p);
    if (held) {
      const offset = pose4(a).invert().multiply(pose4(steps[k].poses[held]));
      carry(held, pose4(p).multiply(offset));
    }
  }

  function carry(name, matrix) {
    const m = meshes[name];
    matrix.decompose(m.position, m.quaternion, m.scale);
    m.updateMatrixWorld(true);
  }

  // -- controls -----------------------------------------------------------------------------
  const scrub = document.getElementById("scrub");
  const caption = document.getElementById("caption");
  const playButton = document.getElementById("play");
  scrub.max = String(last);
  document.getElementById("title").textContent =
    data.problem + (data.pipeline ? " — " + data.pipeline + " (" + data.status + ")" : "");

  function describe(k) {
    // "step 3 / 12: pick(b2), grasp b2 at θ=90°": k actions done, the last one named
    const s = steps[k];
    const where = "step " + k + " / " + last;
    if (!s.action) return where + ": start";
    const a = s.action;
    const degrees = Math.round((a.hand[3] * 180) / Math.PI);
    const end = k === last ? (data.status === "solved" ? " — goal reached" : " — end") : "";
    return where + ": " + a.name + ", " + a.kind + " " + a.object + " at θ=" + degrees + "°" + end;
  }

  let playing = null; // {k, started}: animating action k + 1

  function setStep(k) {
    pause();
    current = Math.max(0, Math.min(last, Math.round(k)));
    showStep(current);
    scrub.value = String(current);
    caption.textContent = describe(current);
    draw();
    return current;
  }

  function actionMs(k) {
    return arm ? Math.max(arm.frames[k].length * FRAME_MS, 300) : TWEEN_MS;
  }

  function tick(now) {
    if (!playing) return;
    if (playing.started === null) playing.started = now;
    const u = (now - playing.started) / actionMs(playing.k);
    if (u >= 1) {
      current = playing.k + 1;
      showStep(current);
      scrub.value = String(current);
      caption.textContent = describe(current);
      if (current >= last) {
        pause();
        draw();
        return;
      }
      playing = { k: current, started: now };
    } else {
      showBetween(playing.k, u);
      caption.textContent = describe(playing.k + 1) + " …";
    }
    draw();
    requestAnimationFrame(tick);
  }

  function play() {
    if (playing || last === 0) return;
    if (current >= last) setStep(0);
    playing = { k: current, started: null };
    playButton.textContent = "\u275A\u275A";
    requestAnimationFrame(tick);
  }

  function pause() {
    playing = null;
    playButton.textContent = "\u25B6";
  }

  playButton.addEventListener("click", () => (playing ? pause() : play()));
  document.getElementById("first").addEventListener("click", () => setStep(0));
  document.getElementById("last").addEventListener("click", () => setStep(last));
  document.getElementById("back").addEventListener("click", () => setStep(current - 1));
  document.getElementById("forward").addEventListener("click", () => setStep(current + 1));
  scrub.addEventListener("input", () => setStep(Number(scrub.value)));
  window.addEventListener("keydown", (e) => {
    const keys = {
      ArrowLeft: () => setStep(current - 1),
      ArrowRight: () => setStep(current + 1),
      Home: () => setStep(0),
      End: () => setStep(last),
      " ": () => (playing ? pause() : play()),
    };
    if (keys[e.key] && e.target.tagName !== "INPUT") {
      keys[e.key]();
      e.preventDefault();
    }
  });

  // -- the view -----------------------------------------------------------------------------
  const controls = new T.OrbitControls(camera, renderer.domElement);
  const cx = t.center[0], cy = t.center[1];
  const reach = Math.max(t.size[0], t.size[1]);
  const away = new T.Vector3(cx - base[0], cy - base[1], 0);
  if (away.length() < 1e-6) away.set(1, 0, 0);
  away.normalize();
  // from the table's far side, a little to the right, high enough to see over the objects;
  // far enough back that an arm reaching up (~0.6 m) stays in the picture
  const dist = Math.max(reach * 1.3, arm ? 1.25 : 0.5);
  const high = arm ? 0.26 : 0.0;
  camera.position.set(
    cx + (away.x * 0.8 + away.y * 0.35) * dist,
    cy + (away.y * 0.8 - away.x * 0.35) * dist,
    high + dist * 0.62
  );
  controls.target.set(cx, cy, high);
  controls.addEventListener("change", draw);
  controls.update();

  function resize() {
    const w = view.clientWidth || 1, h = view.clientHeight || 1;
    renderer.setSize(w, h, false);
    renderer.domElement.style.width = "100%";
    renderer.domElement.style.height = "100%";
    camera.aspect = w / h;
    camera.updateProjectionMatrix();
    draw();
  }

  function draw() {
    renderer.render(scene, camera);
  }

  window.addEventListener("resize", resize);

  // -- hovering an object names it, with its pose as drawn ----------------------------------
  const tip = document.getElementById("tip");
  const ray = new T.Raycaster();
  const pointer = new T.Vector2();
  renderer.domElement.addEventListener("pointermove", (e) => {
    const box = renderer.domElement.getBoundingClientRect();
    pointer.set(((e.clientX - box.left) / box.width) * 2 - 1, -((e.clientY - box.top) / box.height) * 2 + 1);
    ray.setFromCamera(pointer, camera);
    const hit = ray.intersectObjects(Object.values(meshes), false)[0];
    if (!hit) {
      tip.style.display = "none";
      return;
    }
    const [x, y, z, theta] = objectPose(hit.object.name);
    const deg = Math.round((theta * 180) / Math.PI);
    tip.textContent = hit.object.name + "  (" + x.toFixed(3) + ", " + y.toFixed(3) + ", " + z.toFixed(3) + ") m, θ=" + deg + "°";
    tip.style.left = e.clientX + 14 + "px";
    tip.style.top = e.clientY + 10 + "px";
    tip.style.display = "block";
  });

  // -- what tests (and the console) can read ------------------------------------------------
  function objectPose(name) {
    // [x, y, z, theta] of an object's mesh as drawn: its world matrix read back
    const m = meshes[name];
    m.updateMatrixWorld(true);
    const p = new T.Vector3(), q = new T.Quaternion(), s = new T.Vector3();
    m.matrixWorld.decompose(p, q, s);
    const e = new T.Euler().setFromQuaternion(q, "ZYX");
    return [p.x, p.y, p.z, e.z];
  }

  window.tampViewer = {
    data,
    scene,
    meshes,
    steps: last,
    get step() {
      return current;
    },
    get playing() {
      return playing !== null;
    },
    setStep,
    play,
    pause,
    objectPose,
    objectPoses() {
      const out = {};
      for (const name in meshes) out[name] = objectPose(name);
      return out;
    },
    objectMeshes() {
      const out = [];
      scene.traverse((o) => o.isMesh && o.userData.kind === "object" && out.push(o.name));
      return out;
    },
    armLinks() {
      return links.map((l) => l.joint.position.toArray());
    },
    handPose() {
      // [x, y, z, theta] of the fingertips as drawn, or null when no hand is shown
      if (!hand.visible) return null;
      const p = new T.Vector3(), q = new T.Quaternion(), s = new T.Vector3();
      hand.matrix.decompose(p, q, s);
      return [p.x, p.y, p.z, new T.Euler().setFromQuaternion(q, "ZYX").z];
    },
    caption() {
      return caption.textContent;
    },
    screenPoint(name) {
      // where an object's centre is drawn, in page pixels, and its depth (-1 near, 1 far)
      const box = new T.Box3().setFromObject(meshes[name]);
      const c = box.getCenter(new T.Vector3()).project(camera);
      const r = renderer.domElement.getBoundingClientRect();
      return [r.left + ((c.x + 1) / 2) * r.width, r.top + ((1 - c.y) / 2) * r.height, c.z];
    },
    revision: T.REVISION,
    ready: true,
  };
  resize();
  setStep(0);
})();
