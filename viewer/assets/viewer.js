// Fizzy trajectory viewer: the page script of `fizzy view` (viewer/html_writer.hpp).
// Reads the embedded trajectories (#fizzy-data), builds a three.js scene in the world
// frame of SPEC §2 (z up, floor z = 0) and plays it back. Units: m, s, rad.
//
// Geometry, body frame B (SPEC §2): shell radius R centred at O; axle along e1 through
// b e2, spanning the chord L = 2 sqrt(R^2 - b^2); block at P = a e1 + (b + r cos phi) e2 +
// r sin phi e3, i.e. the point r e2 of a rotor at D = a e1 + b e2 turned by phi about e1.
// The pose of B is (x, y, z) and the quaternion q = (w, x, y, z) body -> world.
//
// Between recorded rows, x, y (and z, phi) follow the cubic Hermite interpolant through
// the rows' values and rates (x' = R wy, y' = -R wx while rolling; vx, vy, vz when the
// CSV has them; phi' = phidot), and q the spherical linear one: recorded rows are shown
// exactly, and a 10 Hz evaluate trajectory still swings the block smoothly.
(function () {
  'use strict';

  const PALETTE = ['#1f77b4', '#d62728', '#2ca02c', '#9467bd', '#ff7f0e', '#17becf', '#8c564b', '#e377c2'];
  const MODE_COLORS = { rolling: '#bfe3bf', sliding: '#f5a623', flight: '#d0021b' };
  const FLAG_COLORS = { lift_off: '#d0021b', friction: '#f5a623' };
  const FLAG_NAMES = { lift_off: 'lift-off (N \u2264 0)', friction: 'friction > \u03bcN' };
  const STEEL_DENSITY = 7800;  // kg/m^3: the point-mass block is drawn as a steel cube of its mass

  const scriptStart = performance.now();
  const data = JSON.parse(document.getElementById('fizzy-data').textContent);
  const $ = (id) => document.getElementById(id);
  const errors = window.fizzyErrors || [];

  // ---------------------------------------------------------------- trials and sampling
  const trials = data.trials.map((tr, i) => {
    const n = tr.t.length;
    const R = tr.design.R;
    // Horizontal rates of O: recorded velocity, or the rolling constraint v_O = w x (R e_z).
    let xdot = null, ydot = null;
    if (tr.vx) { xdot = tr.vx; ydot = tr.vy; }
    else if (tr.wx) { xdot = tr.wy.map((w) => R * w); ydot = tr.wx.map((w) => -R * w); }
    return Object.assign({}, tr, {
      n: n, color: PALETTE[i % PALETTE.length], xdot: xdot, ydot: ydot,
      t0: tr.t[0], t1: tr.t[n - 1],
    });
  });
  const T0 = Math.min.apply(null, trials.map((tr) => tr.t0));
  const T1 = Math.max.apply(null, trials.map((tr) => tr.t1));

  // Row k with t[k] <= t < t[k+1] (clamped to the first and last rows).
  function rowAt(tr, t) {
    const ts = tr.t;
    if (t <= ts[0]) return 0;
    if (t >= ts[tr.n - 1]) return tr.n - 1;
    let lo = 0, hi = tr.n - 1;
    while (hi - lo > 1) {
      const mid = (lo + hi) >> 1;
      if (ts[mid] <= t) lo = mid; else hi = mid;
    }
    return lo;
  }

  // Cubic Hermite between (p0, m0) at s = 0 and (p1, m1) at s = 1 over a step h.
  function hermite(p0, m0, p1, m1, h, s) {
    const s2 = s * s, s3 = s2 * s;
    return (2 * s3 - 3 * s2 + 1) * p0 + (s3 - 2 * s2 + s) * h * m0 +
      (-2 * s3 + 3 * s2) * p1 + (s3 - s2) * h * m1;
  }
  function interp(values, rates, k, h, s) {
    if (s === 0) return values[k];
    if (rates) return hermite(values[k], rates[k], values[k + 1], rates[k + 1], h, s);
    return values[k] + s * (values[k + 1] - values[k]);
  }

  // Pose of a trial at time t: {x, y, z, q: THREE.Quaternion, phi, k}.
  const qa = new THREE.Quaternion(), qb = new THREE.Quaternion();
  function poseAt(tr, t) {
    const k = rowAt(tr, t);
    const last = k >= tr.n - 1 || t <= tr.t[0];
    const h = last ? 0 : tr.t[k + 1] - tr.t[k];
    const s = last ? 0 : Math.min(1, Math.max(0, (t - tr.t[k]) / h));
    const q = new THREE.Quaternion(tr.qx[k], tr.qy[k], tr.qz[k], tr.qw[k]);
    if (s > 0) {
      qa.copy(q);
      qb.set(tr.qx[k + 1], tr.qy[k + 1], tr.qz[k + 1], tr.qw[k + 1]);
      THREE.Quaternion.slerp(qa, qb, q, s);
    }
    return {
      k: k,
      x: interp(tr.x, tr.xdot, k, h, s),
      y: interp(tr.y, tr.ydot, k, h, s),
      z: tr.z ? interp(tr.z, tr.vz, k, h, s) : tr.design.R,
      phi: interp(tr.phi, tr.phidot, k, h, s),
      q: q,
    };
  }

  // Value of a plotted column at t: the row in force (u is a zero-order hold).
  function valueAt(tr, key, t) {
    const col = tr[key];
    return col ? col[rowAt(tr, t)] : undefined;
  }

  // ---------------------------------------------------------------- scene
  THREE.Object3D.DefaultUp.set(0, 0, 1);
  const canvas = $('view');
  let renderer;
  try {
    renderer = new THREE.WebGLRenderer({ canvas: canvas, antialias: true, preserveDrawingBuffer: true });
  } catch (e) {
    $('stage').insertAdjacentHTML('beforeend',
      '<p style="padding:2em">This browser offers no WebGL, which the viewer needs: ' + String(e) + '</p>');
    errors.push('WebGL: ' + String(e));
    return;
  }
  renderer.setPixelRatio(window.devicePixelRatio || 1);
  renderer.setClearColor(0xdde4ec);
  renderer.autoClear = false;
  const scene = new THREE.Scene();
  scene.add(new THREE.HemisphereLight(0xffffff, 0x8a8f99, 0.85));
  const sun = new THREE.DirectionalLight(0xffffff, 0.55);
  sun.position.set(2, -3, 5);
  scene.add(sun);

  // Extent of everything drawn on the floor, for the grid and the "fit" view.
  const box = new THREE.Box2();
  trials.forEach((tr) => {
    for (let k = 0; k < tr.n; k++) box.expandByPoint(new THREE.Vector2(tr.x[k], tr.y[k]));
    if (tr.goal) box.expandByPoint(new THREE.Vector2(tr.goal[0], tr.goal[1]));
  });
  box.expandByScalar(0.6);
  const gridCentre = new THREE.Vector2(Math.round(box.getCenter(new THREE.Vector2()).x * 2) / 2,
    Math.round(box.getCenter(new THREE.Vector2()).y * 2) / 2);
  const gridSize = Math.max(2, Math.ceil(2 * Math.max(box.max.x - gridCentre.x, gridCentre.x - box.min.x,
    box.max.y - gridCentre.y, gridCentre.y - box.min.y)));

  // Everything on the floor is drawn first, in layers, without writing depth: nothing is
  // below the floor, so the ball hides it where it should, and coplanar layers cannot
  // z-fight (software WebGL's depth buffer is too coarse for millimetre lifts).
  function onFloor(obj, layer) {
    obj.renderOrder = layer;
    obj.material.depthWrite = false;
    return obj;
  }
  const floor = onFloor(new THREE.Mesh(new THREE.PlaneBufferGeometry(gridSize, gridSize),
    new THREE.MeshBasicMaterial({ color: 0xf3f4f6 })), -5);
  floor.position.set(gridCentre.x, gridCentre.y, 0);
  scene.add(floor);
  // Grid lines as short segments (one per cell): software WebGL (SwiftShader) drops a
  // line whose far end lies behind the camera, which with long lines blanks the grid
  // around a followed ball.
  function grid(step, color, layer) {
    const n = Math.round(gridSize / step), h = gridSize / 2;
    const pos = [];
    for (let i = 0; i <= n; i++) {
      const u = -h + i * step;
      for (let j = 0; j < n; j++) {
        const v0 = -h + j * step, v1 = v0 + step;
        pos.push(u, v0, 0, u, v1, 0, v0, u, 0, v1, u, 0);
      }
    }
    const geo = new THREE.BufferGeometry();
    geo.setAttribute('position', new THREE.Float32BufferAttribute(pos, 3));
    const g = onFloor(new THREE.LineSegments(geo, new THREE.LineBasicMaterial({ color: color })), layer);
    g.position.set(gridCentre.x, gridCentre.y, 0);
    scene.add(g);
  }
  grid(0.1, 0xd5d9df, -4);
  grid(0.5, 0x9ea6b2, -3);
  // World axes at the origin: x red, y green.
  [[1, 0, 0xcc3333], [0, 1, 0x33aa33]].forEach(([ux, uy, c]) => {
    const geo = new THREE.BufferGeometry().setFromPoints([new THREE.Vector3(0, 0, 0.001),
      new THREE.Vector3(0.3 * ux, 0.3 * uy, 0.001)]);
    scene.add(onFloor(new THREE.Line(geo, new THREE.LineBasicMaterial({ color: c })), -1));
  });

  function lineFromRows(tr, z) {
    const pos = new Float32Array(3 * (tr.n + 1));
    for (let k = 0; k < tr.n; k++) { pos[3 * k] = tr.x[k]; pos[3 * k + 1] = tr.y[k]; pos[3 * k + 2] = z; }
    const geo = new THREE.BufferGeometry();
    geo.setAttribute('position', new THREE.BufferAttribute(pos, 3));
    return geo;
  }

  // One ball: the body-frame group and its parts at the design's true geometry.
  function buildBall(tr) {
    const d = tr.design;
    const color = new THREE.Color(tr.color);
    const body = new THREE.Group();
    // Translucent shell; drawn after the parts inside it.
    const shell = new THREE.Mesh(new THREE.SphereBufferGeometry(d.R, 48, 32),
      new THREE.MeshPhongMaterial({ color: color, transparent: true, opacity: 0.16, depthWrite: false, shininess: 60 }));
    shell.renderOrder = 2;
    body.add(shell);
    // Markings: the three great circles of the body planes (normal e1 red, e2 green,
    // e3 blue) and a dot at +e3, so that any rotation of the shell shows.
    const ringGeo = new THREE.TorusBufferGeometry(d.R, 0.0022, 6, 96);
    [[0xd62728, 0, Math.PI / 2], [0x2ca02c, Math.PI / 2, 0], [0x1f5fd0, 0, 0]].forEach(([c, rx, ry]) => {
      const ring = new THREE.Mesh(ringGeo, new THREE.MeshPhongMaterial({ color: c }));
      ring.rotation.set(rx, ry, 0);
      ring.renderOrder = 1;
      body.add(ring);
    });
    const dot = new THREE.Mesh(new THREE.SphereBufferGeometry(0.1 * d.R, 16, 12),
      new THREE.MeshPhongMaterial({ color: 0x111111 }));
    dot.position.set(0, 0, d.R);
    body.add(dot);
    // Axle: slender rod along e1 at b e2 across the chord.
    const L = 2 * Math.sqrt(d.R * d.R - d.b * d.b);
    const metal = new THREE.MeshPhongMaterial({ color: 0x6b7280, shininess: 80 });
    const axle = new THREE.Mesh(new THREE.CylinderBufferGeometry(0.0035, 0.0035, L, 16), metal);
    axle.rotation.z = -Math.PI / 2;  // cylinder axis y -> x (e1)
    axle.position.set(0, d.b, 0);
    body.add(axle);
    // Rotor at D = a e1 + b e2 turning about e1 by phi: arm along its e2, block at r e2.
    const rotor = new THREE.Group();
    rotor.position.set(d.a, d.b, 0);
    body.add(rotor);
    const hub = new THREE.Mesh(new THREE.CylinderBufferGeometry(0.007, 0.007, 0.012, 16), metal);
    hub.rotation.z = -Math.PI / 2;
    rotor.add(hub);
    const arm = new THREE.Mesh(new THREE.CylinderBufferGeometry(0.0025, 0.0025, d.r, 8), metal);
    arm.position.set(0, d.r / 2, 0);
    rotor.add(arm);
    const side = Math.cbrt(d.m_b / STEEL_DENSITY);
    const block = new THREE.Mesh(new THREE.BoxBufferGeometry(side, side, side),
      new THREE.MeshPhongMaterial({ color: color.clone().multiplyScalar(0.75), shininess: 40 }));
    block.position.set(0, d.r, 0);
    rotor.add(block);
    // Centre O.
    const centre = new THREE.Mesh(new THREE.SphereBufferGeometry(0.004, 10, 8),
      new THREE.MeshBasicMaterial({ color: 0x222222 }));
    body.add(centre);
    return { body: body, rotor: rotor, block: block };
  }

  trials.forEach((tr) => {
    tr.group = new THREE.Group();  // everything of this trial (hidden in others' viewports)
    scene.add(tr.group);
    tr.ball = buildBall(tr);
    tr.group.add(tr.ball.body);
    // Shadow under O, for depth.
    tr.shadow = onFloor(new THREE.Mesh(new THREE.CircleBufferGeometry(0.9 * tr.design.R, 32),
      new THREE.MeshBasicMaterial({ color: 0x000000, transparent: true, opacity: 0.14 })), -2);
    tr.group.add(tr.shadow);
    // Whole path faint, path so far solid (its last vertex follows the ball).
    const ghost = onFloor(new THREE.Line(lineFromRows(tr, 0.0008),
      new THREE.LineBasicMaterial({ color: tr.color, transparent: true, opacity: 0.22 })), -1);
    ghost.geometry.setDrawRange(0, tr.n);
    tr.group.add(ghost);
    tr.trace = onFloor(new THREE.Line(lineFromRows(tr, 0.0012), new THREE.LineBasicMaterial({ color: tr.color })), -1);
    tr.trace.frustumCulled = false;
    tr.traceEdited = -1;
    tr.group.add(tr.trace);
    // Start.
    const start = onFloor(new THREE.Mesh(new THREE.RingBufferGeometry(0.02, 0.03, 24),
      new THREE.MeshBasicMaterial({ color: tr.color })), -1);
    start.position.set(tr.x[0], tr.y[0], 0.001);
    tr.group.add(start);
    // Goal: the success disc's rim, a pole and a flag.
    if (tr.goal) {
      const g = new THREE.Group();
      g.position.set(tr.goal[0], tr.goal[1], 0);
      const rim = onFloor(new THREE.Mesh(new THREE.RingBufferGeometry(data.success_radius - 0.008, data.success_radius, 64),
        new THREE.MeshBasicMaterial({ color: 0x15803d })), -1);
      rim.position.z = 0.0015;
      g.add(rim);
      const disc = onFloor(new THREE.Mesh(new THREE.CircleBufferGeometry(data.success_radius, 64),
        new THREE.MeshBasicMaterial({ color: 0x22c55e, transparent: true, opacity: 0.15 })), -2);
      disc.position.z = 0.001;
      g.add(disc);
      const pole = new THREE.Mesh(new THREE.CylinderBufferGeometry(0.004, 0.004, 0.35, 8),
        new THREE.MeshPhongMaterial({ color: 0x444444 }));
      pole.rotation.x = Math.PI / 2;
      pole.position.z = 0.175;
      g.add(pole);
      const flagGeo = new THREE.BufferGeometry().setFromPoints([new THREE.Vector3(0, 0, 0.35),
        new THREE.Vector3(0.12, 0, 0.31), new THREE.Vector3(0, 0, 0.27)]);
      const flag = new THREE.Mesh(flagGeo, new THREE.MeshBasicMaterial({ color: tr.color, side: THREE.DoubleSide }));
      g.add(flag);
      tr.group.add(g);
    }
  });

  // ---------------------------------------------------------------- camera
  const camera = new THREE.PerspectiveCamera(40, 1, 0.03, 200);
  const viewCam = camera.clone();
  const controls = new THREE.OrbitControls(camera, canvas);
  controls.enableDamping = false;
  controls.screenSpacePanning = true;
  const FOLLOW_OFFSET = new THREE.Vector3(-0.32, -0.62, 0.36);
  const ui = {
    playing: false, time: T0, speed: 1, follow: true, followWhich: 0,
    layout: data.layout === 'side' ? 'side' : 'overlay', frames: 0,
  };
  function fitView(fromAbove) {
    const c = box.getCenter(new THREE.Vector2());
    const size = box.getSize(new THREE.Vector2());
    const span = Math.max(size.x, size.y, 1);
    controls.target.set(c.x, c.y, 0);
    if (fromAbove) camera.position.set(c.x, c.y - 0.001 * span, 1.5 * span);
    else camera.position.set(c.x - 0.35 * span, c.y - 1.1 * span, 0.9 * span);
    controls.update();
  }

  // ---------------------------------------------------------------- layout of viewports
  function viewports() {
    const w = canvas.clientWidth, h = canvas.clientHeight;
    if (ui.layout !== 'side' || trials.length === 1) return [{ x: 0, y: 0, w: w, h: h, trial: -1 }];
    const n = trials.length;
    const cols = n <= 3 ? n : Math.ceil(Math.sqrt(n));
    const rows = Math.ceil(n / cols);
    const out = [];
    for (let i = 0; i < n; i++) {
      const c = i % cols, r = Math.floor(i / cols);
      out.push({ x: Math.floor(c * w / cols), y: Math.floor(r * h / rows),
        w: Math.floor(w / cols), h: Math.floor(h / rows), trial: i });
    }
    return out;
  }

  // The stage can change size without a window resize (the tool bar wrapping, fonts
  // arriving): the frame loop calls this whenever the canvas's CSS size changed.
  let sized = [0, 0];
  function resize() {
    const w = canvas.clientWidth, h = canvas.clientHeight;
    sized = [w, h];
    renderer.setSize(w, h, false);
    layoutLabels();
    drawStatic();
  }

  function layoutLabels() {
    const labels = $('labels');
    labels.textContent = '';
    viewports().forEach((vp) => {
      if (vp.trial < 0) return;
      const div = document.createElement('div');
      div.style.left = (vp.x + 4) + 'px';
      div.style.top = (vp.y + 4) + 'px';
      div.style.borderLeft = '4px solid ' + trials[vp.trial].color;
      div.textContent = trials[vp.trial].label;
      labels.appendChild(div);
    });
  }

  // ---------------------------------------------------------------- per-frame update
  const tmp = new THREE.Vector3();
  function update() {
    const t = ui.time;
    trials.forEach((tr) => {
      const p = poseAt(tr, t);
      tr.pose = p;
      tr.ball.body.position.set(p.x, p.y, p.z);
      tr.ball.body.quaternion.copy(p.q);
      tr.ball.rotor.rotation.set(p.phi, 0, 0);
      tr.shadow.position.set(p.x, p.y, 0.0009);
      // Path so far: rows 0..k, then the ball's own point.
      const pos = tr.trace.geometry.attributes.position;
      if (tr.traceEdited >= 0 && tr.traceEdited < tr.n) {
        pos.setXYZ(tr.traceEdited, tr.x[tr.traceEdited], tr.y[tr.traceEdited], 0.0012);
      }
      const j = p.k + 1;
      pos.setXYZ(j, p.x, p.y, 0.0012);
      tr.traceEdited = j;
      pos.needsUpdate = true;
      tr.trace.geometry.setDrawRange(0, j + 1);
    });
  }

  // Where viewport vp looks: the followed ball, or the free orbit target.
  function viewCentre(vp, out) {
    if (vp.trial >= 0) {
      const tr = trials[vp.trial];
      if (ui.follow) return out.set(tr.pose.x, tr.pose.y, 0);
      const ref = trials[0];
      return out.set(controls.target.x + (tr.x[0] - ref.x[0]), controls.target.y + (tr.y[0] - ref.y[0]), controls.target.z);
    }
    return out.copy(controls.target);
  }

  function render() {
    if (ui.follow) {
      const tr = trials[ui.layout === 'side' ? 0 : ui.followWhich];
      tmp.set(tr.pose.x, tr.pose.y, 0).sub(controls.target);
      camera.position.add(tmp);
      controls.target.add(tmp);
      controls.update();
    }
    const full = canvas.clientHeight;
    renderer.setScissorTest(true);
    viewports().forEach((vp) => {
      const y = full - vp.y - vp.h;  // WebGL counts rows from the bottom
      renderer.setViewport(vp.x, y, vp.w, vp.h);
      renderer.setScissor(vp.x, y, vp.w, vp.h);
      trials.forEach((tr, i) => { tr.group.visible = vp.trial < 0 || vp.trial === i; });
      viewCam.copy(camera);
      viewCam.aspect = vp.w / Math.max(1, vp.h);
      viewCam.updateProjectionMatrix();
      if (vp.trial >= 0) {
        viewCentre(vp, tmp);
        viewCam.position.copy(camera.position).sub(controls.target).add(tmp);
      }
      renderer.clear();
      renderer.render(scene, viewCam);
    });
    renderer.setScissorTest(false);
    trials.forEach((tr) => { tr.group.visible = true; });
  }

  // ---------------------------------------------------------------- timeline and plots
  const PLOT_KEYS = ['u', 'phidot', 'normal_force', 'friction_ratio'];
  const plots = Array.from(document.querySelectorAll('canvas.plot')).map((c) => ({ canvas: c, key: c.dataset.key }));
  const timeline = $('timeline');
  const staticLayers = new Map();  // canvas -> offscreen copy of its static part

  function sizeCanvas(c) {
    const dpr = window.devicePixelRatio || 1;
    c.width = Math.max(1, Math.round(c.clientWidth * dpr));
    c.height = Math.max(1, Math.round(c.clientHeight * dpr));
    const g = c.getContext('2d');
    g.setTransform(dpr, 0, 0, dpr, 0, 0);
    return g;
  }
  const xOf = (t, w) => (T1 > T0 ? (t - T0) / (T1 - T0) : 0) * w;

  function plotRange(key) {
    if (key === 'u') return [-1.1, 1.1];
    let lo = Infinity, hi = -Infinity;
    trials.forEach((tr) => (tr[key] || []).forEach((v) => {
      if (v !== null && isFinite(v)) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
    }));
    if (key === 'friction_ratio') { lo = 0; hi = Math.min(Math.max(hi, 1.2), 5); }
    if (key === 'normal_force') { lo = Math.min(lo, 0); }
    if (!(hi > lo)) { lo -= 1; hi += 1; }
    const pad = 0.08 * (hi - lo);
    return [lo - pad, hi + pad];
  }

  function drawSpans(g, w, h, tr) {
    (tr.flags || []).forEach(([a, b, what]) => {
      g.fillStyle = FLAG_COLORS[what];
      g.globalAlpha = 0.18;
      g.fillRect(xOf(a, w), 0, Math.max(1.5, xOf(b, w) - xOf(a, w)), h);
    });
    g.globalAlpha = 1;
  }

  function drawPlot(p) {
    const g = sizeCanvas(p.canvas);
    const w = p.canvas.clientWidth, h = p.canvas.clientHeight;
    g.clearRect(0, 0, w, h);
    const have = trials.filter((tr) => tr[p.key]);
    if (have.length === 0) {
      g.fillStyle = '#888';
      g.font = '12px sans-serif';
      g.fillText(p.key === 'u' ? 'not in the CSV (simulate: pass --case)' : 'not in the CSV', 8, h / 2);
      return;
    }
    const [lo, hi] = plotRange(p.key);
    const yOf = (v) => h - (v - lo) / (hi - lo) * h;
    have.forEach((tr) => drawSpans(g, w, h, tr));
    g.strokeStyle = '#bbb';
    g.setLineDash([3, 3]);
    const refs = p.key === 'friction_ratio' ? [1] : [0];
    refs.forEach((v) => {
      if (v < lo || v > hi) return;
      g.strokeStyle = p.key === 'friction_ratio' ? FLAG_COLORS.friction : (p.key === 'normal_force' ? FLAG_COLORS.lift_off : '#bbb');
      g.beginPath(); g.moveTo(0, yOf(v)); g.lineTo(w, yOf(v)); g.stroke();
    });
    g.setLineDash([]);
    have.forEach((tr) => {
      const col = tr[p.key];
      g.strokeStyle = tr.color;
      g.lineWidth = 1.2;
      g.beginPath();
      for (let k = 0; k < tr.n; k++) {
        const v = col[k] === null ? hi : Math.min(hi, Math.max(lo, col[k]));  // inf (N <= 0) at the top
        const x = xOf(tr.t[k], w);
        if (k === 0) g.moveTo(x, yOf(v));
        else if (p.key === 'u') { g.lineTo(x, yOf(col[k - 1])); g.lineTo(x, yOf(v)); }  // zero-order hold
        else g.lineTo(x, yOf(v));
      }
      g.stroke();
    });
    g.fillStyle = '#666';
    g.font = '10px sans-serif';
    g.fillText(fmt(hi), 3, 10);
    g.fillText(fmt(lo), 3, h - 3);
    p.range = [lo, hi];
  }

  function drawTimeline() {
    const c = timeline;
    const g = sizeCanvas(c);
    const w = c.clientWidth, h = c.clientHeight;
    g.clearRect(0, 0, w, h);
    const axisH = 11;
    const rowH = (h - axisH) / trials.length;
    trials.forEach((tr, i) => {
      const y0 = i * rowH;
      g.fillStyle = '#eef0f3';
      g.fillRect(xOf(tr.t0, w), y0 + 1, xOf(tr.t1, w) - xOf(tr.t0, w), rowH - 2);
      (tr.modes || []).forEach(([a, b, m]) => {
        g.fillStyle = MODE_COLORS[m];
        g.fillRect(xOf(a, w), y0 + 1, Math.max(1, xOf(b, w) - xOf(a, w)), rowH - 2);
      });
      (tr.flags || []).forEach(([a, b, what]) => {
        g.fillStyle = FLAG_COLORS[what];
        const top = what === 'lift_off' ? y0 + 1 : y0 + rowH / 2;
        g.fillRect(xOf(a, w), top, Math.max(2, xOf(b, w) - xOf(a, w)), rowH / 2 - 1);
      });
      g.fillStyle = tr.color;
      g.fillRect(0, y0 + 1, 3, rowH - 2);
      if (tr.success === true) {  // arrival
        const x = xOf(tr.t1, w);
        g.fillStyle = '#15803d';
        g.beginPath(); g.moveTo(x, y0 + 1); g.lineTo(x - 5, y0 + rowH - 1); g.lineTo(x + 5, y0 + rowH - 1); g.fill();
      }
    });
    // Time axis.
    g.fillStyle = '#555';
    g.font = '10px sans-serif';
    const step = niceStep((T1 - T0) / 8);
    for (let t = Math.ceil(T0 / step) * step; t <= T1 + 1e-9; t += step) {
      const x = xOf(t, w);
      g.fillRect(x, h - axisH, 1, 3);
      g.fillText(fmt(t) + ' s', Math.min(x + 2, w - 30), h - 1);
    }
  }

  function niceStep(x) {
    const p = Math.pow(10, Math.floor(Math.log10(Math.max(x, 1e-9))));
    const m = x / p;
    return (m < 1.5 ? 1 : m < 3.5 ? 2 : m < 7.5 ? 5 : 10) * p;
  }
  function fmt(v) {
    const a = Math.abs(v);
    return a >= 100 ? v.toFixed(0) : a >= 10 ? v.toFixed(1) : v.toFixed(2);
  }

  // Static parts are drawn once per size; the cursor and live values on top each frame.
  function drawStatic() {
    plots.forEach(drawPlot);
    drawTimeline();
    [timeline].concat(plots.map((p) => p.canvas)).forEach((c) => {
      let off = staticLayers.get(c);
      if (!off) { off = document.createElement('canvas'); staticLayers.set(c, off); }
      off.width = c.width; off.height = c.height;
      off.getContext('2d').drawImage(c, 0, 0);
    });
  }

  function drawCursors() {
    const cursor = (c, extra) => {
      const g = c.getContext('2d');
      const w = c.clientWidth, h = c.clientHeight;
      g.save();
      g.setTransform(1, 0, 0, 1, 0, 0);
      g.clearRect(0, 0, c.width, c.height);
      g.drawImage(staticLayers.get(c), 0, 0);
      g.restore();
      const x = xOf(ui.time, w);
      g.fillStyle = '#111';
      g.fillRect(x - 0.5, 0, 1.5, h);
      if (extra) extra(g, w, h);
    };
    cursor(timeline);
    plots.forEach((p) => cursor(p.canvas, (g, w) => {
      if (!p.range) return;
      g.font = '11px sans-serif';
      g.textAlign = 'right';
      let y = 12;
      trials.forEach((tr) => {
        const v = valueAt(tr, p.key, ui.time);
        if (v === undefined) return;
        g.fillStyle = tr.color;
        g.fillText(v === null ? '\u221e' : fmt(v), w - 4, y);
        y += 12;
      });
      g.textAlign = 'left';
    }));
  }

  // ---------------------------------------------------------------- controls
  const playBtn = $('play'), slider = $('slider'), clock = $('clock');
  slider.min = String(T0);
  slider.max = String(T1);
  function setPlaying(on) {
    if (on && ui.time >= T1) ui.time = T0;  // play at the end starts over
    ui.playing = on;
    playBtn.innerHTML = on ? '&#10073;&#10073; Pause' : '&#9654; Play';
  }
  function setTime(t) {
    ui.time = Math.min(T1, Math.max(T0, Number(t)));
    ui.dirty = true;
  }
  playBtn.addEventListener('click', () => setPlaying(!ui.playing));
  $('speed').addEventListener('change', (e) => { ui.speed = Number(e.target.value); });
  slider.addEventListener('input', () => setTime(slider.value));
  $('follow').addEventListener('change', (e) => { ui.follow = e.target.checked; controls.enablePan = !ui.follow; });
  const followWhich = $('follow-which');
  trials.forEach((tr, i) => {
    const o = document.createElement('option');
    o.value = String(i);
    o.textContent = tr.label;
    followWhich.appendChild(o);
  });
  followWhich.hidden = trials.length < 2;
  followWhich.addEventListener('change', (e) => { ui.followWhich = Number(e.target.value); });
  const layoutSel = $('layout');
  layoutSel.value = ui.layout;
  layoutSel.parentElement.hidden = trials.length < 2;
  layoutSel.addEventListener('change', (e) => { ui.layout = e.target.value; layoutLabels(); });
  $('top').addEventListener('click', () => { setFollow(false); fitView(true); });
  $('fit').addEventListener('click', () => { setFollow(false); fitView(false); });
  function setFollow(on) { ui.follow = on; $('follow').checked = on; controls.enablePan = !on; }
  function timeFromClick(c, e) {
    const r = c.getBoundingClientRect();
    setTime(T0 + (e.clientX - r.left) / r.width * (T1 - T0));
  }
  [timeline].concat(plots.map((p) => p.canvas)).forEach((c) => c.addEventListener('click', (e) => timeFromClick(c, e)));
  window.addEventListener('keydown', (e) => {
    if (e.target && e.target.tagName === 'SELECT') return;
    const tr = trials[0];
    if (e.key === ' ') { setPlaying(!ui.playing); e.preventDefault(); }
    else if (e.key === 'ArrowRight') setTime(tr.t[Math.min(tr.n - 1, rowAt(tr, ui.time + 1e-12) + 1)]);
    else if (e.key === 'ArrowLeft') setTime(tr.t[Math.max(0, rowAt(tr, ui.time - 1e-12))]);
    else if (e.key === 'Home') setTime(T0);
    else if (e.key === 'End') setTime(T1);
  });
  window.addEventListener('resize', resize);

  // Legend: trials (overlay) and the timeline colours.
  (function legend() {
    const parts = [];
    const esc = (s) => String(s).replace(/[&<>"]/g, (c) => ({ '&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&quot;' })[c]);
    trials.forEach((tr) => parts.push('<span class="sw" style="background:' + tr.color + '"></span>' + esc(tr.label)));
    const flagged = new Set();
    trials.forEach((tr) => (tr.flags || []).forEach((f) => flagged.add(f[2])));
    flagged.forEach((f) => parts.push('<span class="sw" style="background:' + FLAG_COLORS[f] + '"></span>' + FLAG_NAMES[f]));
    const modes = new Set();
    trials.forEach((tr) => (tr.modes || []).forEach((m) => modes.add(m[2])));
    modes.forEach((m) => parts.push('<span class="sw" style="background:' + MODE_COLORS[m] + '"></span>' + m));
    $('legend').innerHTML = parts.join('<br>');
  })();
  $('title').textContent = data.title;

  // ---------------------------------------------------------------- state for tests
  // #fizzy-state and window.fizzyViewer.state(): the time and each ball as drawn (world
  // positions of O and of the block read back from the scene graph).
  function state() {
    scene.updateMatrixWorld(true);
    const w = new THREE.Vector3();
    return {
      t: ui.time, start: T0, end: T1, playing: ui.playing, frames: ui.frames, errors: errors.slice(),
      trials: trials.map((tr) => {
        const p = tr.pose;
        const o = tr.ball.body.getWorldPosition(w).toArray();
        const b = tr.ball.block.getWorldPosition(new THREE.Vector3()).toArray();
        return { label: tr.label, row: p.k, x: p.x, y: p.y, z: p.z, phi: p.phi,
          q: [p.q.w, p.q.x, p.q.y, p.q.z], shell_world: o, block_world: b };
      }),
    };
  }

  // ---------------------------------------------------------------- main loop
  let last = performance.now();
  function frame(now) {
    const dt = Math.min(0.1, Math.max(0, (now - last) / 1000));
    last = now;
    if (ui.playing) {
      ui.time = Math.min(T1, ui.time + dt * ui.speed);
      if (ui.time >= T1) setPlaying(false);
      ui.dirty = true;
    }
    if (canvas.clientWidth !== sized[0] || canvas.clientHeight !== sized[1] ||
        timeline.clientWidth * (window.devicePixelRatio || 1) !== timeline.width) resize();
    update();
    render();
    drawCursors();
    slider.value = String(ui.time);
    clock.textContent = 't = ' + ui.time.toFixed(3) + ' s / ' + T1.toFixed(3) + ' s';
    ui.frames++;
    if (ui.dirty) {
      $('fizzy-state').textContent = JSON.stringify(state());
      ui.dirty = false;
    }
    requestAnimationFrame(frame);
  }

  update();
  camera.position.copy(new THREE.Vector3(trials[0].x[0], trials[0].y[0], 0).add(FOLLOW_OFFSET));
  controls.target.set(trials[0].x[0], trials[0].y[0], 0);
  controls.enablePan = false;
  controls.update();
  resize();
  ui.dirty = true;
  window.fizzyViewer = {
    ready: true,
    readyAt: performance.now(),  // ms since navigation: load cost, for diagnostics
    scriptStart: scriptStart,
    start: T0,
    end: T1,
    setTime: setTime,
    play: () => setPlaying(true),
    pause: () => setPlaying(false),
    setFollow: setFollow,
    fit: (fromAbove) => { setFollow(false); fitView(!!fromAbove); },
    setLayout: (l) => { ui.layout = l; layoutSel.value = l; layoutLabels(); },
    state: state,
  };
  requestAnimationFrame(frame);
})();
