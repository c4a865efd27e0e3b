// capwatch view: plays back the per-cycle data of #capwatch-data (docs/viewer.md, "Data format").
// It shows what the replay recorded and decides nothing: verdicts, margins, pairs and times are
// the watchdog's own.
(function () {
  'use strict';
  var root = document.documentElement;

  // Colours; the test of the page looks for HIGHLIGHT and STOP_RED in a screenshot.
  var CLEAR = new THREE.Color(0x5b8fd6), NEAR = new THREE.Color(0xf0b429);
  var CONTACT = new THREE.Color(0xe8452c), NEUTRAL = new THREE.Color(0x9aa0a8);
  var HIGHLIGHT = 0xff00ff, CRITICAL = 0xffe14d, STOP_RED = '#ff0000';
  var GO_GREEN = '#2f8f46', STOP_LANE = '#b8433a', SKIP_YELLOW = '#e0c020';
  var NEAR_M = 0.1;  // margins from 0 to this many metres blend from "near" to "clear"

  function b64(text) {
    var s = atob(text), n = s.length, out = new Uint8Array(n);
    for (var i = 0; i < n; ++i) out[i] = s.charCodeAt(i);
    return out.buffer;
  }
  function fmt(v, digits) {
    return v === null || v === undefined || !isFinite(v) ? '—' : Number(v).toFixed(digits);
  }
  function el(id) { return document.getElementById(id); }
  function esc(s) {
    return String(s).replace(/[&<>"]/g, function (c) {
      return { '&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&quot;' }[c];
    });
  }

  // ---- data ----
  var D = JSON.parse(el('capwatch-data').textContent);
  if (D.format !== 'capwatch-view' || D.version !== 1) throw new Error('not a capwatch view v1');
  var N = D.cycles, C = D.components.names.length, P = D.pairs.length;
  var T = new Float64Array(b64(D.t));
  var G = new Int16Array(b64(D.geometry.int16));
  if (T.length !== N || G.length !== N * C * 6) throw new Error('view data: wrong array sizes');
  var runs = D.runs.map(function (r) {
    var run = {
      meta: r, stop: new Uint8Array(b64(r.stop)), reason: new Uint8Array(b64(r.reason)),
      pair: new Int16Array(b64(r.pair)), skipped: new Uint8Array(b64(r.skipped)),
      distance: new Float32Array(b64(r.distance)), margin: new Float32Array(b64(r.margin)),
      kappa: new Float32Array(b64(r.kappa)), critical: new Float32Array(b64(r.critical)),
      velocity: new Float32Array(b64(r.velocity)), margins: new Int16Array(b64(r.pair_margins))
    };
    if (run.stop.length !== N || run.margins.length !== N * P || run.critical.length !== 6 * N) {
      throw new Error('view data: wrong run array sizes');
    }
    // The first stop is the replay's (its summary), not recomputed here.
    run.firstStop = r.summary.first_stop_t === null ? -1 : cycleAt(r.summary.first_stop_t);
    run.label = r.backend + ' · ' + r.criterion + (r.backend === 'paper' ? ' · ' + r.skip_policy : '');
    return run;
  });
  var contactT = runs.length ? runs[0].meta.summary.first_contact_t : null;
  var periodS = N > 1 ? (T[N - 1] - T[0]) / (N - 1) : 0;

  function cycleAt(t) {  // the last cycle at or before t
    var lo = 0, hi = N - 1;
    if (N === 0 || t <= T[0]) return 0;
    while (lo < hi) { var mid = (lo + hi + 1) >> 1; if (T[mid] <= t) lo = mid; else hi = mid - 1; }
    return lo;
  }

  // ---- params: ?t=first_stop|first_contact|<s>&run=<i>&speed=<x>&play=1&plot=1, or #stop,
  // #contact, #t=<s> ----
  var params = new URLSearchParams(location.search);
  var hash = location.hash.replace(/^#/, '');
  if (hash === 'stop') params.set('t', 'first_stop');
  else if (hash === 'contact') params.set('t', 'first_contact');
  else if (/^t=/.test(hash)) params.set('t', hash.slice(2));
  var active = Math.min(Math.max(parseInt(params.get('run') || '0', 10) || 0, 0), runs.length - 1);

  // ---- scene (z up, metres) ----
  var viewEl = el('view');
  var renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
  renderer.setPixelRatio(window.devicePixelRatio || 1);
  viewEl.insertBefore(renderer.domElement, viewEl.firstChild);
  var scene = new THREE.Scene();
  scene.background = new THREE.Color(0x1d2127);
  var camera = new THREE.PerspectiveCamera(40, 1, 0.01, 100);
  camera.up.set(0, 0, 1);
  scene.add(new THREE.HemisphereLight(0xffffff, 0x404650, 0.75));
  var sun = new THREE.DirectionalLight(0xffffff, 0.6);
  sun.position.set(2, -3, 4);
  scene.add(sun);

  var centre = D.geometry.centre, unit = D.geometry.unit;
  function coord(i) { return centre[i % 3] + G[i] * unit; }  // i indexes G (component-major)
  var lo = [1e9, 1e9, 1e9], hi = [-1e9, -1e9, -1e9];
  for (var g = 0; g < G.length; g += 97) {
    var x = coord(g), k = g % 3;
    lo[k] = Math.min(lo[k], x); hi[k] = Math.max(hi[k], x);
  }
  var target = new THREE.Vector3((lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2);
  var extent = Math.max(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2], 0.5);
  var floorZ = Math.min(lo[2], 0);
  var grid = new THREE.GridHelper(Math.ceil(extent * 2), Math.ceil(extent * 2) * 4, 0x566070, 0x323945);
  grid.rotation.x = Math.PI / 2;
  grid.position.set(target.x, target.y, floorZ);
  scene.add(grid);

  var cylGeom = new THREE.CylinderGeometry(1, 1, 1, 24, 1, true);
  var sphGeom = new THREE.SphereGeometry(1, 24, 14);
  var highlightMat = new THREE.MeshBasicMaterial({ color: HIGHLIGHT });
  var capsules = [];
  for (var c = 0; c < C; ++c) {
    var mat = new THREE.MeshLambertMaterial({ color: NEUTRAL.clone() });
    var r = Math.max(D.components.radius[c], 1e-3);
    var grp = new THREE.Group();
    var cyl = new THREE.Mesh(cylGeom, mat), s0 = new THREE.Mesh(sphGeom, mat), s1 = new THREE.Mesh(sphGeom, mat);
    s0.scale.setScalar(r); s1.scale.setScalar(r);
    grp.add(cyl); grp.add(s0); grp.add(s1);
    scene.add(grp);
    capsules.push({ cyl: cyl, s0: s0, s1: s1, mat: mat, r: r });
  }
  var critMat = new THREE.MeshBasicMaterial({ color: CRITICAL });
  var crit = [new THREE.Mesh(sphGeom, critMat), new THREE.Mesh(sphGeom, critMat)];
  var arrows = [new THREE.ArrowHelper(new THREE.Vector3(1, 0, 0), new THREE.Vector3(), 0.1, CRITICAL),
                new THREE.ArrowHelper(new THREE.Vector3(1, 0, 0), new THREE.Vector3(), 0.1, CRITICAL)];
  crit.forEach(function (m) { m.scale.setScalar(0.012); scene.add(m); });
  arrows.forEach(function (a) { scene.add(a); });
  var pairLineGeom = new THREE.BufferGeometry();
  pairLineGeom.setAttribute('position', new THREE.BufferAttribute(new Float32Array(6), 3));
  var pairLine = new THREE.Line(pairLineGeom, new THREE.LineBasicMaterial({ color: CRITICAL }));
  scene.add(pairLine);

  // A simple orbit: drag to rotate, wheel to zoom, shift-drag to pan.
  var orbit = { az: -0.9, el: 0.45, dist: extent * 2.1 };
  function placeCamera() {
    camera.position.set(target.x + orbit.dist * Math.cos(orbit.el) * Math.cos(orbit.az),
                        target.y + orbit.dist * Math.cos(orbit.el) * Math.sin(orbit.az),
                        target.z + orbit.dist * Math.sin(orbit.el));
    camera.lookAt(target);
  }
  var drag = null;
  renderer.domElement.addEventListener('mousedown', function (e) { drag = { x: e.clientX, y: e.clientY, pan: e.shiftKey }; });
  window.addEventListener('mouseup', function () { drag = null; });
  window.addEventListener('mousemove', function (e) {
    if (!drag) return;
    var dx = e.clientX - drag.x, dy = e.clientY - drag.y;
    drag.x = e.clientX; drag.y = e.clientY;
    if (drag.pan) {
      var right = new THREE.Vector3().subVectors(camera.position, target).cross(camera.up).normalize();
      target.addScaledVector(right, dx * orbit.dist * 0.002);
      target.z += dy * orbit.dist * 0.002;
    } else {
      orbit.az -= dx * 0.008;
      orbit.el = Math.min(1.5, Math.max(-1.5, orbit.el + dy * 0.008));
    }
    dirty = true;
  });
  renderer.domElement.addEventListener('wheel', function (e) {
    e.preventDefault();
    orbit.dist = Math.min(50, Math.max(0.2, orbit.dist * Math.exp(e.deltaY * 0.001)));
    dirty = true;
  }, { passive: false });

  // ---- per-cycle update ----
  var yAxis = new THREE.Vector3(0, 1, 0), a = new THREE.Vector3(), b = new THREE.Vector3();
  var dir = new THREE.Vector3(), minMargin = new Float32Array(C);
  function marginColour(m, out) {
    if (!isFinite(m)) return out.copy(NEUTRAL);
    if (m < 0) return out.copy(CONTACT);
    return out.copy(NEAR).lerp(CLEAR, Math.min(m / NEAR_M, 1));
  }
  function showCycle(i) {
    var run = runs[active];
    for (var c = 0; c < C; ++c) minMargin[c] = Infinity;
    var any = new Uint8Array(C);
    for (var p = 0; p < P; ++p) {
      var q = run.margins[i * P + p];
      if (q === -32768) continue;
      var m = q * D.margin_unit, pa = D.pairs[p][0], pb = D.pairs[p][1];
      minMargin[pa] = Math.min(minMargin[pa], m); minMargin[pb] = Math.min(minMargin[pb], m);
      any[pa] = any[pb] = 1;
    }
    var dp = run.pair[i], stop = run.stop[i] === 1;
    for (c = 0; c < C; ++c) {
      var base = (i * C + c) * 6, cap = capsules[c];
      a.set(coord(base), coord(base + 1), coord(base + 2));
      b.set(coord(base + 3), coord(base + 4), coord(base + 5));
      cap.s0.position.copy(a); cap.s1.position.copy(b);
      dir.subVectors(b, a);
      var len = dir.length();
      cap.cyl.visible = len > 1e-6;
      if (len > 1e-6) {
        cap.cyl.position.addVectors(a, b).multiplyScalar(0.5);
        cap.cyl.quaternion.setFromUnitVectors(yAxis, dir.divideScalar(len));
        cap.cyl.scale.set(cap.r, len, cap.r);
      }
      marginColour(any[c] ? minMargin[c] : NaN, cap.mat.color);
      var lit = stop && dp >= 0 && (D.pairs[dp][0] === c || D.pairs[dp][1] === c);
      var m2 = lit ? highlightMat : cap.mat;
      cap.cyl.material = m2; cap.s0.material = m2; cap.s1.material = m2;
    }
    var hasCrit = dp >= 0 && isFinite(run.critical[6 * i]);
    var tr = run.meta.response_time || 0.5;
    for (var s = 0; s < 2; ++s) {
      crit[s].visible = hasCrit;
      arrows[s].visible = false;
      if (!hasCrit) continue;
      var o = 6 * i + 3 * s;
      crit[s].position.set(run.critical[o], run.critical[o + 1], run.critical[o + 2]);
      var v = new THREE.Vector3(run.velocity[o], run.velocity[o + 1], run.velocity[o + 2]);
      var speed = v.length();
      if (isFinite(speed) && speed * tr > 0.005) {
        arrows[s].position.copy(crit[s].position);
        arrows[s].setDirection(v.divideScalar(speed));
        var l = speed * tr;
        arrows[s].setLength(l, Math.min(0.3 * l, 0.05), Math.min(0.2 * l, 0.03));
        arrows[s].visible = true;
      }
    }
    pairLine.visible = hasCrit;
    if (hasCrit) {
      var pos = pairLineGeom.attributes.position;
      pos.setXYZ(0, crit[0].position.x, crit[0].position.y, crit[0].position.z);
      pos.setXYZ(1, crit[1].position.x, crit[1].position.y, crit[1].position.z);
      pos.needsUpdate = true;
    }
    // The verdict corner.
    var vEl = el('verdict'), reason = D.reasons[run.reason[i]] || '?';
    var pairName = dp >= 0 ? D.components.names[D.pairs[dp][0]] + '–' + D.components.names[D.pairs[dp][1]] : '';
    vEl.className = stop ? 'stop' : '';
    vEl.innerHTML = (stop ? 'STOP' : 'GO') + '<small>' + esc(stop ? reason : 'margin ' + fmt(run.margin[i], 3) + ' m') +
      (pairName ? ' · ' + esc(pairName) : '') + (stop && isFinite(run.margin[i]) ? ' · margin ' + fmt(run.margin[i], 3) + ' m' : '') +
      (run.skipped[i] ? ' · ' + run.skipped[i] + ' skipped' : '') + '</small>';
    el('time').textContent = 't = ' + fmt(T[i], 3) + ' s (' + (i + 1) + '/' + N + ')';
  }

  // ---- settings corner ----
  function settingsHtml() {
    var s = D.settings, run = runs[active].meta, sum = run.summary;
    var rows = [['cell', s.cell], ['trajectory', s.trajectory],
      ['backend', run.backend], ['criterion', run.criterion], ['skip policy', run.skip_policy],
      ['t_r', fmt(run.response_time, 3) + ' s'], ['S', fmt(run.safety, 3) + ' m'],
      ['ΔT', fmt(periodS * 1000, 2) + ' ms'], ['pairs', P + ' (' + s.pairs_scope + ')'],
      ['revision', s.revision],
      ['first stop', sum.first_stop_t === null ? 'none' : fmt(sum.first_stop_t, 3) + ' s (' + sum.first_stop_reason + ')'],
      ['first contact', contactT === null ? 'none' : fmt(contactT, 3) + ' s'],
      ['lead time', sum.lead_time === null ? 'none' : fmt(sum.lead_time, 3) + ' s'], ['outcome', sum.outcome + (sum.false_stop ? ', false stop' : '') +
        (sum.unjudged_sample ? ' (ground truth ends before ' + sum.unjudged_sample + ')' : '')]];
    return '<table>' + rows.map(function (r) {
      return '<tr><td>' + esc(r[0]) + '</td><td>' + esc(r[1]) + '</td></tr>';
    }).join('') + '</table>';
  }

  // ---- timeline lanes: GO/STOP per cycle, skips, first stop, first contact, lead time ----
  var lanes = el('lanes');
  runs.forEach(function (run, k) {
    var div = document.createElement('div');
    div.className = 'lane';
    div.innerHTML = '<span class="label" title="' + esc(run.label) + '">' + esc(run.label) + '</span><canvas></canvas>';
    lanes.appendChild(div);
    run.canvas = div.querySelector('canvas');
    run.canvas.addEventListener('click', function (e) {
      var rect = run.canvas.getBoundingClientRect();
      seek(cycleAt(T[0] + (e.clientX - rect.left) / rect.width * (T[N - 1] - T[0])));
      selectRun(k);
    });
    var opt = document.createElement('option');
    opt.value = String(k); opt.textContent = run.label;
    el('run').appendChild(opt);
  });
  function xOf(t, w) { return N > 1 ? (t - T[0]) / (T[N - 1] - T[0]) * w : 0; }
  function drawLane(run, cursor) {
    var cv = run.canvas, w = cv.clientWidth, h = cv.clientHeight, dpr = window.devicePixelRatio || 1;
    if (cv.width !== Math.round(w * dpr)) { cv.width = Math.round(w * dpr); cv.height = Math.round(h * dpr); }
    var g2 = cv.getContext('2d');
    g2.setTransform(dpr, 0, 0, dpr, 0, 0);
    g2.fillStyle = '#1b1f25'; g2.fillRect(0, 0, w, h);
    var top = 6, bar = h - 12;
    for (var px = 0; px < w; ++px) {  // a column is STOP when any of its cycles is
      var i0 = cycleAt(T[0] + px / w * (T[N - 1] - T[0])), i1 = cycleAt(T[0] + (px + 1) / w * (T[N - 1] - T[0]));
      var st = 0, sk = 0;
      for (var i = i0; i <= i1; ++i) { st |= run.stop[i]; sk |= run.skipped[i] ? 1 : 0; }
      g2.fillStyle = st ? STOP_LANE : GO_GREEN; g2.fillRect(px, top, 1, bar);
      if (sk) { g2.fillStyle = SKIP_YELLOW; g2.fillRect(px, h - 5, 1, 4); }
    }
    var sum = run.meta.summary;
    if (run.firstStop >= 0) {
      var xs = xOf(T[run.firstStop], w);
      g2.fillStyle = STOP_RED; g2.fillRect(xs - 1.5, 0, 3, h);
      if (contactT !== null && contactT >= T[run.firstStop]) {
        var xc0 = xOf(contactT, w);
        g2.fillStyle = '#ffffff'; g2.fillRect(xs, 2, xc0 - xs, 2);
        g2.font = '11px system-ui, sans-serif'; g2.textBaseline = 'top';
        g2.fillText('lead ' + fmt(sum.lead_time, 3) + ' s', Math.min(xs + 4, w - 90), top + 2);
      }
    }
    if (contactT !== null) {
      var xc = xOf(contactT, w);
      g2.fillStyle = '#000000'; g2.fillRect(xc - 2, 0, 4, h);
      g2.fillStyle = '#ffffff'; g2.fillRect(xc - 0.5, 0, 1, h);
    }
    g2.fillStyle = '#4fc3ff'; g2.fillRect(xOf(T[cursor], w) - 1, 0, 2, h);
  }

  // ---- the plot of the deciding pair's distance, margin and kappa ----
  var plot = el('plot');
  function drawPlot(cursor) {
    if (!plot.classList.contains('shown')) return;
    var run = runs[active], w = plot.clientWidth, h = plot.clientHeight, dpr = window.devicePixelRatio || 1;
    if (plot.width !== Math.round(w * dpr)) { plot.width = Math.round(w * dpr); plot.height = Math.round(h * dpr); }
    var g2 = plot.getContext('2d');
    g2.setTransform(dpr, 0, 0, dpr, 0, 0);
    g2.fillStyle = '#1b1f25'; g2.fillRect(0, 0, w, h);
    var left = 50, right = 50, top = 14, bottom = 16, pw = w - left - right, ph = h - top - bottom;
    var ymin = Infinity, ymax = -Infinity, kmin = Infinity, kmax = -Infinity;
    for (var i = 0; i < N; ++i) {
      [run.distance[i], run.margin[i]].forEach(function (v) { if (isFinite(v)) { ymin = Math.min(ymin, v); ymax = Math.max(ymax, v); } });
      var kv = run.kappa[i];
      if (isFinite(kv) && kv > 0) { kmin = Math.min(kmin, Math.log10(kv)); kmax = Math.max(kmax, Math.log10(kv)); }
    }
    if (!isFinite(ymin)) { ymin = -1; ymax = 1; }
    ymin = Math.min(ymin, 0); if (ymax - ymin < 1e-6) ymax = ymin + 1;
    if (!isFinite(kmin)) { kmin = 0; kmax = 1; } if (kmax - kmin < 1e-6) kmax = kmin + 1;
    function X(k) { return left + xOf(T[k], pw); }
    function Y(v) { return top + (ymax - v) / (ymax - ymin) * ph; }
    function K(v) { return top + (kmax - Math.log10(v)) / (kmax - kmin) * ph; }
    g2.strokeStyle = '#555e6b'; g2.strokeRect(left, top, pw, ph);
    g2.beginPath(); g2.moveTo(left, Y(0)); g2.lineTo(left + pw, Y(0)); g2.stroke();
    function series(arr, f, colour) {
      g2.strokeStyle = colour; g2.beginPath();
      var pen = false;
      for (var k = 0; k < N; ++k) {
        var v = arr[k];
        if (!isFinite(v) || (f === K && !(v > 0))) { pen = false; continue; }
        if (pen) g2.lineTo(X(k), f(v)); else g2.moveTo(X(k), f(v));
        pen = true;
      }
      g2.stroke();
    }
    series(run.distance, Y, '#5b8fd6'); series(run.margin, Y, '#f0b429'); series(run.kappa, K, '#7bd88f');
    g2.fillStyle = '#e6e6e6'; g2.font = '11px system-ui, sans-serif'; g2.textBaseline = 'top';
    g2.fillText(fmt(ymax, 2) + ' m', 2, top); g2.fillText(fmt(ymin, 2) + ' m', 2, top + ph - 12);
    g2.fillText('κ 1e' + fmt(kmax, 1), left + pw + 4, top); g2.fillText('κ 1e' + fmt(kmin, 1), left + pw + 4, top + ph - 12);
    g2.fillText('deciding pair: distance (blue), margin (amber), κ (green, log)', left + 4, 1);
    g2.fillStyle = '#4fc3ff'; g2.fillRect(X(cursor) - 1, top, 2, ph);
  }

  // ---- playback ----
  var current = 0, playing = false, simT = N ? T[0] : 0, speed = 1, dirty = true, last = null;
  function seek(i) { current = Math.max(0, Math.min(N - 1, i)); simT = T[current]; dirty = true; }
  function setPlaying(p) { playing = p; el('play').innerHTML = p ? '&#10074;&#10074;' : '&#9654;'; last = null; }
  el('play').addEventListener('click', function () {
    if (!playing && current === N - 1) seek(0);
    setPlaying(!playing);
  });
  window.addEventListener('keydown', function (e) {
    if (e.code === 'Space') { e.preventDefault(); el('play').click(); }
  });
  el('speed').addEventListener('change', function () { speed = Number(el('speed').value); });
  var scrub = el('scrubber');
  scrub.max = String(Math.max(N - 1, 0));
  scrub.addEventListener('input', function () { setPlaying(false); seek(Number(scrub.value)); });
  el('to-stop').addEventListener('click', function () {
    setPlaying(false);
    if (runs[active].firstStop >= 0) seek(runs[active].firstStop);
  });
  el('to-contact').addEventListener('click', function () {
    setPlaying(false);
    if (contactT !== null) seek(cycleAt(contactT));
  });
  function selectRun(k) {
    active = k; el('run').value = String(k); el('settings').innerHTML = settingsHtml();
    el('to-stop').disabled = runs[active].firstStop < 0;
    dirty = true;
  }
  el('run').addEventListener('change', function () { selectRun(Number(el('run').value)); });
  el('plot-toggle').addEventListener('click', function () { plot.classList.toggle('shown'); resize(); });
  el('to-stop').disabled = runs[active].firstStop < 0;
  el('to-contact').disabled = contactT === null;

  function resize() {
    var w = viewEl.clientWidth, h = viewEl.clientHeight;
    renderer.setSize(w, h);
    camera.aspect = w / Math.max(h, 1);
    camera.updateProjectionMatrix();
    dirty = true;
  }
  window.addEventListener('resize', resize);

  function frame(now) {
    if (playing && N > 1) {
      if (last !== null) simT += (now - last) / 1000 * speed;
      last = now;
      if (simT >= T[N - 1]) { simT = T[N - 1]; setPlaying(false); }
      var i = cycleAt(simT);
      if (i !== current) { current = i; dirty = true; }
    }
    if (dirty) render();
    requestAnimationFrame(frame);
  }
  function render() {
    dirty = false;
    scrub.value = String(current);
    placeCamera();
    if (N) showCycle(current);
    renderer.render(scene, camera);
    runs.forEach(function (run) { drawLane(run, current); });
    drawPlot(current);
  }

  // ---- start ----
  el('run').value = String(active);
  el('settings').innerHTML = settingsHtml();
  if (params.get('plot') === '1') plot.classList.add('shown');
  if (params.get('speed')) { speed = Number(params.get('speed')) || 1; el('speed').value = String(speed); }
  var tp = params.get('t');
  if (tp === 'first_stop') seek(runs[active].firstStop >= 0 ? runs[active].firstStop : 0);
  else if (tp === 'first_contact') seek(contactT !== null ? cycleAt(contactT) : 0);
  else if (tp !== null && isFinite(Number(tp))) seek(cycleAt(Number(tp)));
  else seek(0);
  resize();
  render();
  (window.capwatchEarlyErrors || []).forEach(window.capwatchReport);
  if (params.get('play') === '1') setPlaying(true);
  requestAnimationFrame(frame);
  // Rendered once with the requested jump: what a test waits for.
  root.setAttribute('data-capwatch', 'ready');
  root.setAttribute('data-capwatch-cycle', String(current));
  root.setAttribute('data-capwatch-verdict', N && runs.length && runs[active].stop[current] ? 'stop' : 'go');
})();
