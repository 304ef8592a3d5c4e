// The report pages' script (igev_report, report/report.h): sortable tables, the 3-D viewer (three.js
// r111 from Debian's libjs-three: THREE, THREE.OrbitControls, THREE.PLYLoader), the gallery's links
// to the viewer, and the self-check that turns every failure into the page's status.
//
// Data comes from scripts loaded before this one (file:// pages cannot fetch() local files):
//   window.IGEV_REPORT  figures and scene description (report/data.js)
//   window.IGEV_BLOBS   base64 payloads by name: packed clouds (report/cloud_pack.h), the mesh as a
//                       binary PLY; optional ones (mesh, DTU error clouds) are loaded on request by
//                       adding a <script> tag.
// Status: #igev-status gets data-status="ok" or "error" (its text lists the errors), data-load-ms
// (from the first script to the end of the checks) and data-canvas (the viewer's canvas rectangle in
// CSS pixels), and one console line "igev-report: status ...". #camera=N selects camera N when the
// page opens. With #selftest in the URL the page
// also loads every optional payload and every full-size image it links, and draws every colour mode,
// before it reports; report/browser_test.cc reads all of this from headless Chromium.
(function () {
  'use strict';

  var R = window.IGEV_REPORT || {};
  var errors = window.IGEV_ERRORS || (window.IGEV_ERRORS = []);
  var selftest = /selftest/.test(window.location.hash);
  var pending = 0;
  var loadedEvent = false;
  var finished = false;
  var viewer = null;

  function log(message) { console.log('igev-report: ' + message); }
  function fail(message) { if (errors.indexOf(message) < 0) errors.push(message); }
  function byId(id) { return document.getElementById(id); }
  function all(selector, root) { return Array.prototype.slice.call((root || document).querySelectorAll(selector)); }
  function formatBytes(b) {
    if (b < 1e3) return b + ' B';
    if (b < 1e6) return (b / 1e3).toFixed(1) + ' kB';
    if (b < 1e9) return (b / 1e6).toFixed(1) + ' MB';
    return (b / 1e9).toFixed(2) + ' GB';
  }

  // ---------------------------------------------------------------- sortable tables
  function makeSortable(table) {
    var headers = all('thead th', table);
    headers.forEach(function (th, column) {
      th.addEventListener('click', function () {
        var ascending = th.getAttribute('data-order') !== 'asc';
        headers.forEach(function (h) { h.removeAttribute('data-order'); });
        th.setAttribute('data-order', ascending ? 'asc' : 'desc');
        var body = table.tBodies[0];
        var rows = Array.prototype.slice.call(body.rows);
        rows.sort(function (a, b) {
          var ka = a.cells[column] ? a.cells[column].getAttribute('data-sort') : '';
          var kb = b.cells[column] ? b.cells[column].getAttribute('data-sort') : '';
          if (ka === '' || ka === null) return kb === '' || kb === null ? 0 : 1;  // empty keys last
          if (kb === '' || kb === null) return -1;
          var na = parseFloat(ka), nb = parseFloat(kb);
          var numeric = !isNaN(na) && !isNaN(nb) && isFinite(ka) && isFinite(kb);
          var c = numeric ? na - nb : ka.localeCompare(kb, undefined, {numeric: true});
          return ascending ? c : -c;
        });
        rows.forEach(function (r) { body.appendChild(r); });
      });
    });
  }

  // ---------------------------------------------------------------- payloads
  function decodeBase64(text) {
    var binary = window.atob(text);
    var n = binary.length;
    var bytes = new Uint8Array(n);
    for (var i = 0; i < n; i++) bytes[i] = binary.charCodeAt(i);
    return bytes;
  }

  // Loads report/<file> by a <script> tag (once) and calls done(bytes) with IGEV_BLOBS[name] decoded.
  var scriptsLoading = {};
  function loadBlob(name, file, done) {
    var blobs = window.IGEV_BLOBS || {};
    if (blobs[name] !== undefined) { done(decodeBase64(blobs[name])); return; }
    if (scriptsLoading[file]) { scriptsLoading[file].push(done); return; }
    scriptsLoading[file] = [done];
    pending++;
    var s = document.createElement('script');
    s.src = file;
    s.onload = function () {
      var b = (window.IGEV_BLOBS || {})[name];
      var waiting = scriptsLoading[file];
      delete scriptsLoading[file];
      if (b === undefined) {
        fail(file + ' did not define ' + name);
      } else {
        var bytes = decodeBase64(b);
        waiting.forEach(function (f) {
          try { f(bytes); } catch (e) { fail('showing ' + name + ': ' + e); }
        });
      }
      settle();
    };
    s.onerror = function () { delete scriptsLoading[file]; settle(); };  // the error trap records it
    document.body.appendChild(s);
  }

  // The packed cloud of report/cloud_pack.h -> positions (Float32Array), colours (Uint8Array RGB),
  // scalars (Uint8Array, 0 = none) or null.
  function decodeCloud(meta, bytes) {
    var n = meta.count;
    var expected = n * (meta.has_scalar ? 10 : 9);
    if (bytes.length !== expected) throw new Error('cloud ' + meta.name + ': ' + bytes.length + ' bytes, expected ' + expected);
    var q = new Uint16Array(bytes.buffer, 0, 3 * n);
    var positions = new Float32Array(3 * n);
    var min = meta.min, step = meta.step;
    for (var i = 0; i < n; i++) {
      positions[3 * i] = min[0] + q[3 * i] * step[0];
      positions[3 * i + 1] = min[1] + q[3 * i + 1] * step[1];
      positions[3 * i + 2] = min[2] + q[3 * i + 2] * step[2];
    }
    return {
      positions: positions,
      colors: bytes.subarray(6 * n, 9 * n),
      scalars: meta.has_scalar ? bytes.subarray(9 * n, 10 * n) : null
    };
  }

  // Turbo colour map (Mikhailov 2019, polynomial fit), t in [0, 1] -> [r, g, b] in 0..255.
  function turbo(t) {
    t = Math.min(1, Math.max(0, t));
    var r = 34.61 + t * (1172.33 - t * (10793.56 - t * (33300.12 - t * (38394.49 - t * 14825.05))));
    var g = 23.31 + t * (557.33 + t * (1225.33 - t * (3574.96 - t * (1073.77 + t * 707.56))));
    var b = 27.2 + t * (3211.1 - t * (15327.97 - t * (27814.0 - t * (22569.18 - t * 6838.66))));
    return [Math.max(0, Math.min(255, r)), Math.max(0, Math.min(255, g)), Math.max(0, Math.min(255, b))];
  }
  function scalarColors(scalars) {
    var lut = [];
    for (var k = 1; k < 256; k++) lut[k] = turbo((k - 1) / 254);
    var out = new Uint8Array(3 * scalars.length);
    for (var i = 0; i < scalars.length; i++) {
      var c = scalars[i] === 0 ? [90, 90, 90] : lut[scalars[i]];
      out[3 * i] = c[0]; out[3 * i + 1] = c[1]; out[3 * i + 2] = c[2];
    }
    return out;
  }

  // ---------------------------------------------------------------- 3-D viewer
  function Viewer(container, scene) {
    var self = this;
    this.container = container;
    this.canvasBox = container.querySelector('.canvas-box');
    this.desc = scene;
    this.layers = {};
    this.cameraCenters = [];
    this.selected = -1;
    this.renderer = new THREE.WebGLRenderer({antialias: false});
    this.renderer.setPixelRatio(window.devicePixelRatio || 1);
    this.renderer.setClearColor(0x1d1f21);
    this.canvasBox.appendChild(this.renderer.domElement);
    this.scene = new THREE.Scene();
    var radius = scene.radius > 0 ? scene.radius : 1;
    this.radius = radius;
    this.camera = new THREE.PerspectiveCamera(50, 1, radius * 1e-3, radius * 100);
    if (scene.up) this.camera.up.set(scene.up[0], scene.up[1], scene.up[2]);
    this.camera.add(new THREE.DirectionalLight(0xffffff, 0.7));
    this.scene.add(this.camera);
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x444444, 0.6));
    this.controls = new THREE.OrbitControls(this.camera, this.renderer.domElement);
    this.controls.addEventListener('change', function () { self.render(); });
    this.pointSize = 2;
    this.resetView();
    this.resize();
    window.addEventListener('resize', function () { self.resize(); });
    this.renderer.domElement.addEventListener('click', function (e) { self.pick(e); });
  }

  Viewer.prototype.resize = function () {
    var w = this.canvasBox.clientWidth || 800, h = this.canvasBox.clientHeight || 500;
    this.renderer.setSize(w, h);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.render();
  };

  Viewer.prototype.render = function () { this.renderer.render(this.scene, this.camera); };

  Viewer.prototype.resetView = function () {
    var c = this.desc.center || [0, 0, 0];
    var d = this.desc.view_direction || [1, 1, 1];
    var len = Math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]) || 1;
    var dist = this.radius * 2.4;
    this.controls.target.set(c[0], c[1], c[2]);
    this.camera.position.set(c[0] + d[0] / len * dist, c[1] + d[1] / len * dist, c[2] + d[2] / len * dist);
    this.camera.lookAt(this.controls.target);
    this.controls.update();
  };

  // Adds a packed cloud as layer `name`; modes: {rgb, scalar} colour arrays by mode name.
  Viewer.prototype.addCloud = function (name, meta, bytes) {
    var cloud = decodeCloud(meta, bytes);
    var geometry = new THREE.BufferGeometry();
    geometry.setAttribute('position', new THREE.BufferAttribute(cloud.positions, 3));
    var colors = {rgb: cloud.colors};
    if (cloud.scalars) colors.scalar = scalarColors(cloud.scalars);
    geometry.setAttribute('color', new THREE.BufferAttribute(cloud.colors, 3, true));
    geometry.computeBoundingSphere();
    var material = new THREE.PointsMaterial({size: this.pointSize, sizeAttenuation: false, vertexColors: THREE.VertexColors});
    var points = new THREE.Points(geometry, material);
    this.scene.add(points);
    this.layers[name] = {object: points, colors: colors, mode: 'rgb', count: meta.count};
    return this.layers[name];
  };

  Viewer.prototype.setColors = function (name, mode) {
    var layer = this.layers[name];
    if (!layer || !layer.colors[mode] || layer.mode === mode) return;
    layer.object.geometry.setAttribute('color', new THREE.BufferAttribute(layer.colors[mode], 3, true));
    layer.mode = mode;
  };

  Viewer.prototype.show = function (name, visible) {
    if (this.layers[name]) this.layers[name].object.visible = visible;
  };

  Viewer.prototype.setPointSize = function (size) {
    this.pointSize = size;
    for (var k in this.layers) {
      var m = this.layers[k].object.material;
      if (m && m.isPointsMaterial) m.size = size;
    }
  };

  Viewer.prototype.addMesh = function (bytes) {
    var geometry = new THREE.PLYLoader().parse(bytes.buffer);
    geometry.computeVertexNormals();
    var hasColor = !!geometry.getAttribute('color');
    var material = new THREE.MeshStandardMaterial({
      color: hasColor ? 0xffffff : 0xb0b0b0, vertexColors: hasColor ? THREE.VertexColors : THREE.NoColors,
      side: THREE.DoubleSide, roughness: 0.9, metalness: 0.0});
    var mesh = new THREE.Mesh(geometry, material);
    this.scene.add(mesh);
    this.layers.mesh = {object: mesh, colors: {}, mode: 'rgb'};
  };

  // Frusta of every camera as one line set; the selected one again in a highlight colour.
  Viewer.prototype.addCameras = function (cameras) {
    var n = cameras.length;
    if (!n) return;
    var positions = new Float32Array(n * 8 * 2 * 3);
    var k = 0;
    function put(p) { positions[k++] = p[0]; positions[k++] = p[1]; positions[k++] = p[2]; }
    cameras.forEach(function (cam) {
      for (var i = 0; i < 4; i++) {
        put(cam.center); put(cam.corners[i]);
        put(cam.corners[i]); put(cam.corners[(i + 1) % 4]);
      }
    });
    var geometry = new THREE.BufferGeometry();
    geometry.setAttribute('position', new THREE.BufferAttribute(positions, 3));
    var lines = new THREE.LineSegments(geometry, new THREE.LineBasicMaterial({color: 0xf0c000}));
    this.scene.add(lines);
    this.layers.cameras = {object: lines, colors: {}, mode: 'rgb'};
    this.cameras = cameras;
    var highlight = new THREE.BufferGeometry();
    highlight.setAttribute('position', new THREE.BufferAttribute(new Float32Array(8 * 2 * 3), 3));
    this.highlight = new THREE.LineSegments(highlight, new THREE.LineBasicMaterial({color: 0xff3030}));
    this.highlight.visible = false;
    this.scene.add(this.highlight);
  };

  Viewer.prototype.selectCamera = function (index) {
    if (!this.cameras || index < 0 || index >= this.cameras.length) return;
    var cam = this.cameras[index];
    var a = this.highlight.geometry.getAttribute('position');
    var k = 0;
    for (var i = 0; i < 4; i++) {
      [cam.center, cam.corners[i], cam.corners[i], cam.corners[(i + 1) % 4]].forEach(function (p) {
        a.array[k++] = p[0]; a.array[k++] = p[1]; a.array[k++] = p[2];
      });
    }
    a.needsUpdate = true;
    this.highlight.geometry.computeBoundingSphere();
    this.highlight.visible = true;
    this.selected = index;
    this.render();
    showCamera(cam);
  };

  // A click picks the camera whose centre is nearest on screen (within 14 px).
  Viewer.prototype.pick = function (event) {
    if (!this.cameras || !this.layers.cameras || !this.layers.cameras.object.visible) return;
    var rect = this.renderer.domElement.getBoundingClientRect();
    var x = event.clientX - rect.left, y = event.clientY - rect.top;
    var best = -1, bestDist = 14;
    var v = new THREE.Vector3();
    for (var i = 0; i < this.cameras.length; i++) {
      var c = this.cameras[i].center;
      v.set(c[0], c[1], c[2]).project(this.camera);
      if (v.z < -1 || v.z > 1) continue;
      var sx = (v.x + 1) / 2 * rect.width, sy = (1 - v.y) / 2 * rect.height;
      var d = Math.sqrt((sx - x) * (sx - x) + (sy - y) * (sy - y));
      if (d < bestDist) { bestDist = d; best = i; }
    }
    if (best >= 0) this.selectCamera(best);
  };

  // The side panel: the selected view's image and its gallery figures.
  function showCamera(cam) {
    var panel = byId('camera-panel');
    if (!panel) return;
    panel.innerHTML = '';
    var title = document.createElement('h3');
    title.textContent = cam.name;
    panel.appendChild(title);
    if (cam.image) {
      var link = document.createElement('a');
      link.href = cam.image;
      var img = document.createElement('img');
      img.src = cam.image;
      img.alt = cam.name;
      link.appendChild(img);
      panel.appendChild(link);
    } else {
      var p = document.createElement('p');
      p.textContent = 'image not found in the workspace';
      panel.appendChild(p);
    }
    var card = document.querySelector('.view-card[data-view="' + cam.view + '"]');
    if (card) {
      var figures = card.querySelector('.figures');
      if (figures) panel.appendChild(figures.cloneNode(true));
      all('.view-card.selected').forEach(function (c) { c.classList.remove('selected'); });
      card.classList.add('selected');
    }
  }

  // ---------------------------------------------------------------- workspace page
  function setupWorkspaceViewer() {
    var box = byId('viewer');
    if (!box || !R.scene) return;
    if (typeof THREE === 'undefined' || !THREE.OrbitControls || !THREE.PLYLoader) {
      box.querySelector('.canvas-box').innerHTML =
          '<p class="note">No 3-D view: three.js was not found when the report was written (Debian package libjs-three).</p>';
      if (R.scene.viewer_expected) fail('three.js is missing from report/');
      return;
    }
    try {
      viewer = new Viewer(box, R.scene);
    } catch (e) {
      box.querySelector('.canvas-box').innerHTML = '<p class="note">WebGL is not available in this browser: ' + e + '</p>';
      fail('WebGL unavailable: ' + e);
      return;
    }
    var blobs = window.IGEV_BLOBS || {};
    var clouds = R.scene.clouds || {};
    ['fused', 'error', 'sparse'].forEach(function (name) {
      var meta = clouds[name];
      if (!meta) return;
      if (blobs[meta.blob] === undefined) { fail('cloud ' + name + ': ' + meta.file + ' did not define ' + meta.blob); return; }
      viewer.addCloud(name, meta, decodeBase64(blobs[meta.blob]));
    });
    viewer.addCameras(R.scene.cameras || []);
    // The error cloud replaces the fused one in "error" mode; the sparse points start hidden when a
    // fused cloud exists.
    viewer.show('error', false);
    if (clouds.fused) viewer.show('sparse', false);

    var colorSelect = byId('color-mode');
    function applyColorMode() {
      var mode = colorSelect ? colorSelect.value : 'rgb';
      var showFused = byId('show-cloud') ? byId('show-cloud').checked : true;
      if (mode === 'error') {
        viewer.show('fused', false);
        viewer.show('error', showFused);
      } else {
        viewer.show('error', false);
        viewer.show('fused', showFused);
        viewer.setColors('fused', mode === 'confidence' ? 'scalar' : 'rgb');
      }
      var legend = byId('color-legend');
      if (legend) legend.textContent = (R.scene.legends || {})[mode] || '';
      viewer.render();
    }
    viewer.applyColorMode = applyColorMode;
    if (colorSelect) colorSelect.addEventListener('change', applyColorMode);
    [['show-cloud', null], ['show-sparse', 'sparse'], ['show-cameras', 'cameras']].forEach(function (pair) {
      var box = byId(pair[0]);
      if (!box) return;
      box.addEventListener('change', function () {
        if (pair[1]) { viewer.show(pair[1], box.checked); viewer.render(); } else { applyColorMode(); }
      });
      if (pair[1]) viewer.show(pair[1], box.checked);
    });
    var meshBox = byId('show-mesh');
    if (meshBox && R.scene.mesh) {
      meshBox.addEventListener('change', function () {
        if (viewer.layers.mesh) { viewer.show('mesh', meshBox.checked); viewer.render(); return; }
        if (!meshBox.checked) return;
        var status = byId('mesh-status');
        if (status) status.textContent = 'loading ' + formatBytes(R.scene.mesh.bytes) + '...';
        loadMesh(function () {
          if (status) status.textContent = '';
          viewer.show('mesh', meshBox.checked);
          viewer.render();
        });
      });
    }
    var size = byId('point-size');
    if (size) size.addEventListener('input', function () { viewer.setPointSize(parseFloat(size.value)); viewer.render(); });
    var reset = byId('reset-view');
    if (reset) reset.addEventListener('click', function () { viewer.resetView(); viewer.render(); });
    all('.view-card').forEach(function (card) {
      var index = parseInt(card.getAttribute('data-camera'), 10);
      if (isNaN(index) || index < 0) return;
      var button = card.querySelector('.locate');
      if (button) {
        button.addEventListener('click', function () {
          viewer.selectCamera(index);
          byId('viewer').scrollIntoView({behavior: 'smooth'});
        });
      }
    });
    applyColorMode();
    // report.html#camera=N opens with camera N selected (a link to one view).
    var wanted = /camera=(\d+)/.exec(window.location.hash);
    if (wanted) viewer.selectCamera(parseInt(wanted[1], 10));
  }

  function loadMesh(done) {
    loadBlob(R.scene.mesh.blob, R.scene.mesh.file, function (bytes) {
      if (!viewer.layers.mesh) viewer.addMesh(bytes);
      done();
    });
  }

  // ---------------------------------------------------------------- DTU page: one viewer, clouds on request
  function setupEvalViewer() {
    var box = byId('viewer');
    if (!box || !R.eval_clouds) return;
    if (typeof THREE === 'undefined' || !THREE.OrbitControls) {
      box.querySelector('.canvas-box').innerHTML = '<p class="note">No 3-D view: three.js was not found when the report was written.</p>';
      if (R.viewer_expected) fail('three.js is missing from report/');
      return;
    }
    var names = Object.keys(R.eval_clouds);
    if (!names.length) return;
    var first = R.eval_clouds[names[0]];
    try {
      viewer = new Viewer(box, {center: first.center, radius: first.radius, view_direction: [0.3, -1, 0.6], up: [0, 0, 1]});
    } catch (e) {
      fail('WebGL unavailable: ' + e);
      return;
    }
    var label = byId('cloud-label');
    var wanted = null;
    // Loads a cloud (once) and shows it unless another one was asked for meanwhile; show = false
    // only loads it (the self-test).
    function showCloud(name, show) {
      var meta = R.eval_clouds[name];
      if (show !== false) wanted = name;
      loadBlob(meta.blob, meta.file, function (bytes) {
        if (!viewer.layers[name]) viewer.addCloud(name, meta, bytes);
        if (wanted !== name) return;
        for (var k in viewer.layers) viewer.show(k, k === name);
        if (label) label.textContent = meta.label;
        viewer.render();
      });
    }
    viewer.showCloud = showCloud;
    all('button[data-cloud]').forEach(function (b) {
      b.addEventListener('click', function () {
        showCloud(b.getAttribute('data-cloud'));
        box.scrollIntoView({behavior: 'smooth'});
      });
    });
    showCloud(names[0]);
  }

  // ---------------------------------------------------------------- self-check
  function checkImage(img) {
    if (img.complete) {
      if (!img.naturalWidth) fail('image did not load: ' + decodeURI(img.getAttribute('src')));
      return;
    }
    pending++;
    var done = function () {
      img.removeEventListener('load', done);
      img.removeEventListener('error', done);
      if (!img.naturalWidth) fail('image did not load: ' + decodeURI(img.getAttribute('src')));
      settle();
    };
    img.addEventListener('load', done);
    img.addEventListener('error', done);
  }

  function probeImage(src) {
    pending++;
    var img = new Image();
    img.onload = function () { settle(); };
    img.onerror = function () { fail('linked image did not load: ' + decodeURI(src)); settle(); };
    img.src = src;
  }

  // Sorts each table by its first all-numeric column both ways and checks the order.
  function checkSorting() {
    all('table.sortable').forEach(function (table, t) {
      var body = table.tBodies[0];
      if (!body || body.rows.length < 2) return;
      var headers = all('thead th', table);
      for (var c = 0; c < headers.length; c++) {
        var keys = Array.prototype.map.call(body.rows, function (r) { return r.cells[c] ? r.cells[c].getAttribute('data-sort') : ''; });
        if (!keys.every(function (k) { return k !== '' && k !== null && isFinite(k); })) continue;
        [1, -1].forEach(function (sign) {
          headers[c].click();
          var values = Array.prototype.map.call(body.rows, function (r) { return parseFloat(r.cells[c].getAttribute('data-sort')); });
          for (var i = 1; i < values.length; i++) {
            if (sign * (values[i] - values[i - 1]) < 0) { fail('table ' + t + ' column ' + c + ' not sorted'); return; }
          }
        });
        return;
      }
    });
  }

  function runSelftest() {
    checkSorting();
    all('a[data-check]').forEach(function (a) { probeImage(a.getAttribute('href')); });
    if (viewer && R.scene) {
      (R.scene.cameras || []).forEach(function (cam) { if (cam.image) probeImage(cam.image); });
      var select = byId('color-mode');
      if (select) {
        all('option', select).forEach(function (o) { select.value = o.value; viewer.applyColorMode(); });
        select.value = 'rgb';
        viewer.applyColorMode();
      }
      if (R.scene.cameras && R.scene.cameras.length) viewer.selectCamera(0);
      if (R.scene.mesh) {
        loadMesh(function () {
          viewer.show('mesh', true);
          viewer.render();
          viewer.show('mesh', false);
          viewer.render();
        });
      }
    }
    if (viewer && R.eval_clouds) {
      var names = Object.keys(R.eval_clouds);
      names.forEach(function (name) { viewer.showCloud(name, false); });
    }
  }

  function settle() {
    pending--;
    if (pending <= 0 && loadedEvent) finish();
  }

  function finish() {
    if (finished) return;
    finished = true;
    all('img').forEach(function (img) {
      if (img.complete && !img.naturalWidth) fail('image did not load: ' + decodeURI(img.getAttribute('src')));
    });
    if (viewer) viewer.render();
    var status = byId('igev-status');
    var ms = Date.now() - (window.IGEV_T0 || Date.now());
    var state = errors.length ? 'error' : 'ok';
    if (status) {
      status.setAttribute('data-status', state);
      status.setAttribute('data-load-ms', String(ms));
      if (viewer) {
        var r = viewer.renderer.domElement.getBoundingClientRect();
        status.setAttribute('data-canvas', [Math.round(r.left + window.scrollX), Math.round(r.top + window.scrollY),
                                            Math.round(r.width), Math.round(r.height)].join(','));
      }
      status.textContent = errors.join('\n');
    }
    if (errors.length) {
      var banner = document.createElement('div');
      banner.className = 'error-banner';
      banner.textContent = 'This page found problems: ' + errors.join('; ');
      document.body.insertBefore(banner, document.body.firstChild);
    }
    log('status ' + state + ' after ' + ms + ' ms' + (errors.length ? ': ' + errors.length + ' problem(s)' : ''));
  }

  // ---------------------------------------------------------------- start
  all('table.sortable').forEach(makeSortable);
  try {
    if (R.kind === 'workspace') setupWorkspaceViewer();
    if (R.kind === 'dtu') setupEvalViewer();
  } catch (e) {
    fail('viewer: ' + (e && e.stack ? e.stack.split('\n')[0] : e));
  }
  pending++;  // released by the load event
  window.addEventListener('load', function () {
    loadedEvent = true;
    // Lazy images (the evaluation pages' maps) load as they scroll into view; the self-test loads
    // them all now so that every one is checked, a normal visit checks the others only.
    if (selftest) all('img[loading="lazy"]').forEach(function (img) { img.loading = 'eager'; });
    all('img').forEach(function (img) { if (selftest || img.getAttribute('loading') !== 'lazy') checkImage(img); });
    if (selftest) runSelftest();
    settle();
  });
})();
