// The teaching page of `hexskin teach --web`: draws the box humanoid, turns presses on its faces
// into touches (push time = hold time), and shows the robot's answer, which the person accepts or
// corrects (the protocol of 003/004). Every decision is the server's: this page only draws and
// sends JSON commands over the WebSocket (docs/TEACHING.md, "In the browser").
'use strict';

const $ = (id) => document.getElementById(id);
const canvas = $('canvas');
const ctx = canvas.getContext('2d');

const st = {
  ws: null, robot: null, pose: null, session: null, startS: 0, endS: 2, time: 0,
  playing: false, lastFrame: 0, guess: null, correcting: false, moved: new Set(),
  presses: new Map(), pushes: {}, shift: false, orbit: null, hover: null, drawn: [],
  cam: { az: 0.6, el: 0.3, dist: 0.95, target: [0, 0, 0.2] },
  poseBusy: false, poseNext: null, anim: null,
};

// Hooks for the browser test (tests/web/teach_browser.mjs) and for a curious person's console.
window.hexskin = {
  ready: false, answers: [], errors: [], guesses: [], learned: [],
  faceAt: (name) => faceScreenPoint(name),
  send: (msg) => send(msg),
};

// ---- the socket -------------------------------------------------------------------------------

function connect() {
  const asked = new URLSearchParams(location.search).get('session');
  const q = asked ? '?session=' + encodeURIComponent(asked) : '';
  const ws = new WebSocket((location.protocol === 'https:' ? 'wss://' : 'ws://') + location.host + '/ws' + q);
  st.ws = ws;
  ws.onmessage = (ev) => {
    let m;
    try { m = JSON.parse(ev.data); } catch (e) { return showError('the server sent something that is not JSON'); }
    window.hexskin.answers.push(m);
    logAnswer(m);
    for (const k of Object.keys(m)) if (handlers[k]) handlers[k](m[k]);
  };
  ws.onclose = () => showError('connection closed — reload the page to continue this session');
  ws.onerror = () => showError('cannot reach the server');
}

function send(msg) {
  if (!st.ws || st.ws.readyState !== WebSocket.OPEN) return showError('not connected');
  st.ws.send(typeof msg === 'string' ? msg : JSON.stringify(msg));
}

const handlers = {
  robot(r) { st.robot = r; $('robot-name').textContent = r.name; buildSliders(r.joints); },
  state(s) {
    st.session = s.session; st.startS = s.start_s; st.endS = s.end_s;
    $('session').textContent = s.session;
    $('touches').textContent = s.touches;
    $('examples').textContent = s.examples;
    const tl = $('timeline');
    tl.min = s.start_s; tl.max = s.end_s;
    const url = new URL(location.href);
    if (url.searchParams.get('session') !== s.session) {
      url.searchParams.set('session', s.session);
      history.replaceState(null, '', url);
    }
    setStatus('session ' + s.session + ' — pick an instant, then touch the robot');
    requestPose({ time_s: st.time });
  },
  motion(m) { drawTicks(m.keyframes); },
  pose(p) {
    st.pose = p; st.poseBusy = false;
    $('class').textContent = p.class;
    draw();
    if (st.poseNext) { const n = st.poseNext; st.poseNext = null; requestPose(n); }
    if (!window.hexskin.ready) window.hexskin.ready = true;
  },
  guess(g) {
    st.guess = g; st.correcting = false;
    window.hexskin.guesses.push(g);
    $('touches').textContent = Number($('touches').textContent) + 1;
    showGuess(g);
    animate(g.before_rad, g.posture_rad, g.time_s);
  },
  accepted() {
    st.guess = null; hide('guess-panel'); hide('correct-panel');
    setStatus('accepted — the posture stays; touch again or pick another instant');
  },
  learned(l) {
    window.hexskin.learned.push(l);
    $('examples').textContent = l.examples;
    st.guess = null; st.correcting = false; hide('guess-panel'); hide('correct-panel');
    setStatus('example stored (' + l.examples + ' in all) — the robot will answer this touch so next time');
    requestPose({ time_s: st.time });
  },
  context() {},
  error(e) { st.poseBusy = false; window.hexskin.errors.push(e); showError(e); },
};

// ---- status and panels ------------------------------------------------------------------------

function setStatus(t) { const s = $('status'); s.textContent = t; s.className = ''; }
function showError(t) { const s = $('status'); s.textContent = t; s.className = 'error'; }
function show(id) { $(id).classList.remove('hidden'); }
function hide(id) { $(id).classList.add('hidden'); }

function logAnswer(m) {
  const el = $('answers');
  const key = Object.keys(m)[0];
  if (key === 'pose') return;
  const line = document.createElement('div');
  line.textContent = key + ' ' + JSON.stringify(m[key]).slice(0, 160);
  el.prepend(line);
  while (el.childNodes.length > 40) el.removeChild(el.lastChild);
}

const deg = (rad) => (rad * 180 / Math.PI).toFixed(1) + '°';

function showGuess(g) {
  const changed = Object.entries(g.modification_rad).filter(([, v]) => Math.abs(v) > 1e-6);
  $('guess-text').textContent = g.considered === 0
    ? 'The robot does not know this touch yet: it did not move. Correct it to teach what you meant.'
    : 'From ' + g.considered + ' example(s), at ' + g.time_s.toFixed(2) + ' s:';
  const ul = $('changes');
  ul.replaceChildren(...changed.map(([j, v]) => {
    const li = document.createElement('li');
    li.textContent = j + ' ' + (v > 0 ? '+' : '') + deg(v);
    return li;
  }));
  show('guess-panel'); hide('correct-panel');
  setStatus('the robot answered — accept, correct, or touch again');
}

function buildSliders(joints) {
  const box = $('sliders');
  box.replaceChildren(...joints.map((j) => {
    const row = document.createElement('div');
    row.className = 'joint';
    row.innerHTML = '<label></label><input type="range" step="0.01"><span></span>';
    row.querySelector('label').textContent = j.name;
    const input = row.querySelector('input');
    input.min = j.lower_rad; input.max = j.upper_rad; input.dataset.joint = j.name;
    input.addEventListener('input', () => {
      st.moved.add(j.name); row.classList.add('moved');
      row.querySelector('span').textContent = deg(Number(input.value));
      requestPose({ time_s: st.guess ? st.guess.time_s : st.time, joints_rad: sliderPosture() });
    });
    return row;
  }));
}

function sliderPosture() {
  const q = {};
  for (const input of $('sliders').querySelectorAll('input')) q[input.dataset.joint] = Number(input.value);
  return q;
}

function startCorrecting() {
  if (!st.guess) return;
  st.correcting = true; st.moved.clear();
  for (const row of $('sliders').children) {
    const input = row.querySelector('input');
    input.value = st.guess.posture_rad[input.dataset.joint];
    row.classList.remove('moved');
    row.querySelector('span').textContent = deg(Number(input.value));
  }
  show('correct-panel');
  setStatus('drag the joints to what you meant, then store the example');
}

function storeCorrection() {
  if (!st.guess) return;
  const q = sliderPosture();
  const joints_rad = {};
  for (const j of st.moved) joints_rad[j] = q[j];
  send({ correct: { joints_rad } });
}

$('accept').onclick = () => send({ accept: {} });
$('correct').onclick = startCorrecting;
$('store').onclick = storeCorrection;
$('cancel').onclick = () => {
  st.correcting = false; hide('correct-panel');
  if (st.guess) requestPose({ time_s: st.guess.time_s });
};

// ---- the timeline -----------------------------------------------------------------------------

function drawTicks(keyframes) {
  const span = Math.max(st.endS - st.startS, 1e-9);
  $('ticks').replaceChildren(...keyframes.map((k) => {
    const s = document.createElement('span');
    s.style.left = (100 * (k.time_s - st.startS) / span) + '%';
    s.title = 'keyframe at ' + k.time_s.toFixed(2) + ' s';
    return s;
  }));
}

function setTime(t) {
  st.time = Math.min(Math.max(t, st.startS), st.endS);
  $('timeline').value = st.time;
  $('time').textContent = st.time.toFixed(2);
  requestPose({ time_s: st.time });
}

$('timeline').addEventListener('input', (e) => setTime(Number(e.target.value)));
$('play').onclick = () => {
  st.playing = !st.playing;
  $('play').textContent = st.playing ? '❚❚ pause' : '▶ play';
  st.lastFrame = performance.now();
  if (st.playing) requestAnimationFrame(playStep);
};

function playStep(now) {
  if (!st.playing) return;
  let t = st.time + (now - st.lastFrame) / 1000;
  st.lastFrame = now;
  if (t > st.endS) t = st.startS;
  setTime(t);
  requestAnimationFrame(playStep);
}

// ---- poses: asked of the server, one at a time ------------------------------------------------

function requestPose(p) {
  if (st.poseBusy) { st.poseNext = p; return; }
  st.poseBusy = true;
  send({ pose: p });
}

// The robot's answer as a motion: from the posture before the touch to the guessed one.
function animate(from, to, timeS) {
  const t0 = performance.now(), dur = 400;
  const step = (now) => {
    const a = Math.min((now - t0) / dur, 1);
    const q = {};
    for (const j of Object.keys(to)) q[j] = from[j] + a * (to[j] - from[j]);
    requestPose({ time_s: timeS, joints_rad: q });
    if (a < 1) requestAnimationFrame(step);
  };
  requestAnimationFrame(step);
}

// ---- drawing ----------------------------------------------------------------------------------

const FACES = [ // name, outward normal in the box frame, corner indices (bit 0: +x, 1: +y, 2: +z)
  ['front', [1, 0, 0], [1, 3, 7, 5]], ['back', [-1, 0, 0], [0, 4, 6, 2]],
  ['left', [0, 1, 0], [2, 6, 7, 3]], ['right', [0, -1, 0], [0, 1, 5, 4]],
  ['top', [0, 0, 1], [4, 5, 7, 6]], ['bottom', [0, 0, -1], [0, 2, 3, 1]],
];

function rot(q, v) { // rotate v by the unit quaternion q = [x, y, z, w]
  const [x, y, z, w] = q;
  const tx = 2 * (y * v[2] - z * v[1]), ty = 2 * (z * v[0] - x * v[2]), tz = 2 * (x * v[1] - y * v[0]);
  return [v[0] + w * tx + (y * tz - z * ty), v[1] + w * ty + (z * tx - x * tz), v[2] + w * tz + (x * ty - y * tx)];
}
const add = (a, b) => [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
const norm = (a) => { const l = Math.hypot(...a) || 1; return [a[0] / l, a[1] / l, a[2] / l]; };

function camera() {
  const c = st.cam, ce = Math.cos(c.el);
  const eye = add(c.target, [c.dist * ce * Math.cos(c.az), c.dist * ce * Math.sin(c.az), c.dist * Math.sin(c.el)]);
  const f = norm(sub(c.target, eye)), r = norm(cross(f, [0, 0, 1])), u = cross(r, f);
  const w = canvas.clientWidth, h = canvas.clientHeight, fpx = 1.4 * Math.min(w, h);
  const project = (p) => {
    const d = sub(p, eye), z = Math.max(dot(d, f), 1e-4);
    return [w / 2 + fpx * dot(d, r) / z, h / 2 - fpx * dot(d, u) / z];
  };
  return { eye, project };
}

function faceColour(name, light) {
  const pushing = [...st.presses.values()].some((p) => p.face === name);
  let rgb = [196, 190, 178];
  if (st.guess && st.guess.push_ms[name] !== undefined) rgb = [150, 180, 225];
  if (st.pushes[name] !== undefined) rgb = [240, 160, 60];
  if (pushing) rgb = [220, 60, 50];
  else if (st.hover === name) rgb = rgb.map((v) => Math.min(255, v + 35));
  return 'rgb(' + rgb.map((v) => Math.round(v * light)).join(',') + ')';
}

function draw() {
  const dpr = window.devicePixelRatio || 1;
  const w = canvas.clientWidth, h = canvas.clientHeight;
  if (canvas.width !== Math.round(w * dpr) || canvas.height !== Math.round(h * dpr)) {
    canvas.width = Math.round(w * dpr); canvas.height = Math.round(h * dpr);
  }
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  ctx.clearRect(0, 0, w, h);
  if (!st.robot || !st.pose) return;
  const cam = camera();
  drawFloor(cam);
  const faces = [];
  const light = norm([0.4, 0.3, 0.85]);
  st.robot.links.forEach((link, li) => {
    const lp = st.pose.links[li];
    for (const b of link.boxes) {
      const corners = [];
      for (let c = 0; c < 8; c++) {
        const local = [(c & 1 ? 1 : -1) * b.half[0], (c & 2 ? 1 : -1) * b.half[1], (c & 4 ? 1 : -1) * b.half[2]];
        corners.push(add(lp.p, rot(lp.q, add(b.p, rot(b.q, local)))));
      }
      for (const [face, n, idx] of FACES) {
        const normal = rot(lp.q, rot(b.q, n));
        const pts = idx.map((i) => corners[i]);
        const centre = pts.reduce(add).map((v) => v / 4);
        if (dot(normal, sub(cam.eye, centre)) <= 0) continue;
        const name = link.name + '/' + face;
        faces.push({ name, depth: Math.hypot(...sub(cam.eye, centre)), screen: pts.map(cam.project),
          light: 0.55 + 0.45 * Math.max(0, dot(normal, light)) });
      }
    }
  });
  faces.sort((a, b) => b.depth - a.depth);
  for (const f of faces) {
    ctx.beginPath();
    f.screen.forEach(([x, y], i) => (i ? ctx.lineTo(x, y) : ctx.moveTo(x, y)));
    ctx.closePath();
    ctx.fillStyle = faceColour(f.name, f.light);
    ctx.fill();
    ctx.strokeStyle = 'rgba(40,40,40,0.55)';
    ctx.lineWidth = 1;
    ctx.stroke();
  }
  st.drawn = faces;
  drawCog(cam);
}

function drawFloor(cam) {
  ctx.strokeStyle = '#d6d6cf';
  ctx.lineWidth = 1;
  for (let i = -6; i <= 6; i++) {
    const a = i * 0.05;
    for (const [p, q] of [[[a, -0.3, 0], [a, 0.3, 0]], [[-0.3, a, 0], [0.3, a, 0]]]) {
      const [x0, y0] = cam.project(p), [x1, y1] = cam.project(q);
      ctx.beginPath(); ctx.moveTo(x0, y0); ctx.lineTo(x1, y1); ctx.stroke();
    }
  }
}

function drawCog(cam) {
  const c = st.pose.cog_m;
  const [x, y] = cam.project(c), [fx, fy] = cam.project([c[0], c[1], 0]);
  ctx.strokeStyle = '#1f6feb'; ctx.setLineDash([3, 3]);
  ctx.beginPath(); ctx.moveTo(x, y); ctx.lineTo(fx, fy); ctx.stroke(); ctx.setLineDash([]);
  ctx.fillStyle = '#1f6feb';
  ctx.beginPath(); ctx.arc(x, y, 4, 0, 2 * Math.PI); ctx.fill();
}

// ---- picking and touching ---------------------------------------------------------------------

function inside(pt, poly) {
  let sign = 0;
  for (let i = 0; i < poly.length; i++) {
    const a = poly[i], b = poly[(i + 1) % poly.length];
    const c = (b[0] - a[0]) * (pt[1] - a[1]) - (b[1] - a[1]) * (pt[0] - a[0]);
    if (c !== 0) { if (sign === 0) sign = Math.sign(c); else if (Math.sign(c) !== sign) return false; }
  }
  return true;
}

function pick(x, y) {
  for (let i = st.drawn.length - 1; i >= 0; i--) if (inside([x, y], st.drawn[i].screen)) return st.drawn[i].name;
  return null;
}

// The page coordinates of the middle of a visible face (null when it faces away or is hidden).
function faceScreenPoint(name) {
  const r = canvas.getBoundingClientRect();
  for (let i = st.drawn.length - 1; i >= 0; i--) {
    const f = st.drawn[i];
    if (f.name !== name) continue;
    const [x, y] = f.screen.reduce((a, b) => [a[0] + b[0], a[1] + b[1]]).map((v) => v / 4);
    return pick(x, y) === name ? { x: r.left + x, y: r.top + y } : null;
  }
  return null;
}

function local(ev) { const r = canvas.getBoundingClientRect(); return [ev.clientX - r.left, ev.clientY - r.top]; }

canvas.addEventListener('pointerdown', (ev) => {
  const [x, y] = local(ev);
  const face = pick(x, y);
  canvas.setPointerCapture(ev.pointerId);
  if (face) {
    st.presses.set(ev.pointerId, { face, t0: performance.now() });
    st.shift = st.shift || ev.shiftKey;
  } else if (st.presses.size === 0) {
    st.orbit = { id: ev.pointerId, x, y };
  }
  draw();
});

canvas.addEventListener('pointermove', (ev) => {
  const [x, y] = local(ev);
  if (st.orbit && st.orbit.id === ev.pointerId) {
    st.cam.az -= (x - st.orbit.x) * 0.01;
    st.cam.el = Math.min(1.4, Math.max(-0.2, st.cam.el + (y - st.orbit.y) * 0.01));
    st.orbit.x = x; st.orbit.y = y;
    draw();
  } else if (st.presses.size === 0) {
    const h = pick(x, y);
    if (h !== st.hover) { st.hover = h; draw(); }
  }
});

function release(ev) {
  const p = st.presses.get(ev.pointerId);
  if (st.orbit && st.orbit.id === ev.pointerId) st.orbit = null;
  if (!p) return;
  st.presses.delete(ev.pointerId);
  const ms = Math.round((performance.now() - p.t0) * 10) / 10;
  st.pushes[p.face] = (st.pushes[p.face] || 0) + ms;
  showPending();
  if (st.presses.size === 0 && !(st.shift || ev.shiftKey)) sendTouch();
  draw();
}
canvas.addEventListener('pointerup', release);
canvas.addEventListener('pointercancel', release);

window.addEventListener('keydown', (ev) => { if (ev.key === 'Shift') st.shift = true; });
window.addEventListener('keyup', (ev) => {
  if (ev.key !== 'Shift') return;
  st.shift = false;
  if (st.presses.size === 0 && Object.keys(st.pushes).length) sendTouch();
});

function showPending() {
  const names = Object.entries(st.pushes).map(([f, ms]) => f + ' ' + ms.toFixed(0) + ' ms');
  $('pending').textContent = names.length ? 'touch: ' + names.join(', ') + (st.shift ? ' (release Shift to send)' : '') : '';
}

function sendTouch() {
  const push_ms = st.pushes;
  st.pushes = {};
  showPending();
  if (Object.keys(push_ms).length === 0) return;
  send({ touch: { time_s: st.time, push_ms } });
}

canvas.addEventListener('wheel', (ev) => {
  ev.preventDefault();
  st.cam.dist = Math.min(3, Math.max(0.3, st.cam.dist * Math.exp(ev.deltaY * 0.001)));
  draw();
}, { passive: false });

window.addEventListener('resize', draw);
connect();
