// minemap report: the interactive 3D view (three.js r111, global THREE).
// Reads the blobs of <script id="viewer-data">, builds the scene and renders on demand.
// Orbit: drag to rotate, wheel to zoom, right-drag or shift-drag to pan, double-click to reset.
(function () {
  "use strict";

  function decode(base64, Type) {
    if (!base64) return new Type(0);
    var text = atob(base64);
    var bytes = new Uint8Array(text.length);
    for (var i = 0; i < text.length; ++i) bytes[i] = text.charCodeAt(i);
    return new Type(bytes.buffer);
  }

  // {low, step, data}: uint16 per axis, p = low + q * step (see viewer.cpp).
  function decodeQuantized(blob) {
    var q = decode(blob.data, Uint16Array);
    var out = new Float32Array(q.length);
    for (var i = 0; i < q.length; i += 3) {
      for (var k = 0; k < 3; ++k) out[i + k] = blob.low[k] + q[i + k] * blob.step[k];
    }
    return out;
  }

  function bounds(arrays) {
    var low = [Infinity, Infinity, Infinity], high = [-Infinity, -Infinity, -Infinity];
    arrays.forEach(function (a) {
      for (var i = 0; i + 2 < a.length; i += 3) {
        for (var k = 0; k < 3; ++k) {
          if (a[i + k] < low[k]) low[k] = a[i + k];
          if (a[i + k] > high[k]) high[k] = a[i + k];
        }
      }
    });
    if (!isFinite(low[0])) return { low: new THREE.Vector3(-1, -1, -1), high: new THREE.Vector3(1, 1, 1) };
    return { low: new THREE.Vector3().fromArray(low), high: new THREE.Vector3().fromArray(high) };
  }

  function makePoints(xyz, rgb, size) {
    var geometry = new THREE.BufferGeometry();
    geometry.setAttribute("position", new THREE.BufferAttribute(xyz, 3));
    var material = new THREE.PointsMaterial({ size: size, sizeAttenuation: true });
    if (rgb.length === xyz.length) {
      geometry.setAttribute("color", new THREE.BufferAttribute(rgb, 3, true));
      material.vertexColors = THREE.VertexColors;
    } else {
      material.color = new THREE.Color(0x9aa0a6);
    }
    return new THREE.Points(geometry, material);
  }

  // One cube per voxel, drawn as instances of a unit box, coloured by height.
  function makeVoxels(centres, edge, zLow, zHigh) {
    var box = new THREE.BoxBufferGeometry(1, 1, 1);
    var geometry = new THREE.InstancedBufferGeometry();
    geometry.index = box.index;
    geometry.setAttribute("position", box.attributes.position);
    geometry.setAttribute("normal", box.attributes.normal);
    geometry.setAttribute("offset", new THREE.InstancedBufferAttribute(centres, 3));
    geometry.maxInstancedCount = centres.length / 3;
    var material = new THREE.ShaderMaterial({
      uniforms: {
        edge: { value: edge * 0.92 },
        zLow: { value: zLow },
        zHigh: { value: Math.max(zHigh, zLow + 1e-6) },
      },
      vertexShader: [
        "attribute vec3 offset;",
        "uniform float edge, zLow, zHigh;",
        "varying vec3 vColor;",
        "void main() {",
        "  float t = clamp((offset.z - zLow) / (zHigh - zLow), 0.0, 1.0);",
        "  vec3 base = mix(vec3(0.16, 0.42, 0.85), vec3(0.96, 0.56, 0.14), t);",
        "  float light = 0.55 + 0.45 * abs(dot(normal, normalize(vec3(0.3, 0.5, 0.8))));",
        "  vColor = base * light;",
        "  gl_Position = projectionMatrix * modelViewMatrix * vec4(position * edge + offset, 1.0);",
        "}",
      ].join("\n"),
      fragmentShader: [
        "varying vec3 vColor;",
        "void main() { gl_FragColor = vec4(vColor, 1.0); }",
      ].join("\n"),
    });
    var mesh = new THREE.Mesh(geometry, material);
    mesh.frustumCulled = false;  // the box's bounds are not the instances' bounds
    return mesh;
  }

  function makeLine(xyz, color) {
    var geometry = new THREE.BufferGeometry();
    geometry.setAttribute("position", new THREE.BufferAttribute(xyz, 3));
    return new THREE.Line(geometry, new THREE.LineBasicMaterial({ color: color }));
  }

  // Our own orbit control around a target, z up: spherical angles and a distance.
  function OrbitView(camera, element, render, home) {
    var state = {};
    function reset() {
      state.target = home.target.clone();
      state.azimuth = home.azimuth;
      state.elevation = home.elevation;
      state.distance = home.distance;
    }
    function apply() {
      var c = Math.cos(state.elevation);
      var offset = new THREE.Vector3(
        state.distance * c * Math.cos(state.azimuth),
        state.distance * c * Math.sin(state.azimuth),
        state.distance * Math.sin(state.elevation));
      camera.position.copy(state.target).add(offset);
      camera.near = state.distance / 1000;
      camera.far = state.distance * 100;
      camera.updateProjectionMatrix();
      camera.lookAt(state.target);
      render();
    }
    function pan(dx, dy) {
      var scale = (2 * state.distance * Math.tan((camera.fov * Math.PI) / 360)) /
                  element.clientHeight;
      var right = new THREE.Vector3().setFromMatrixColumn(camera.matrix, 0);
      var up = new THREE.Vector3().setFromMatrixColumn(camera.matrix, 1);
      state.target.addScaledVector(right, -dx * scale).addScaledVector(up, dy * scale);
    }
    var drag = null;
    element.addEventListener("contextmenu", function (e) { e.preventDefault(); });
    element.addEventListener("pointerdown", function (e) {
      drag = { x: e.clientX, y: e.clientY, pan: e.button === 2 || e.shiftKey };
      element.setPointerCapture(e.pointerId);
    });
    element.addEventListener("pointerup", function () { drag = null; });
    element.addEventListener("pointermove", function (e) {
      if (!drag) return;
      var dx = e.clientX - drag.x, dy = e.clientY - drag.y;
      drag.x = e.clientX;
      drag.y = e.clientY;
      if (drag.pan) {
        pan(dx, dy);
      } else {
        state.azimuth -= dx * 0.008;
        state.elevation = Math.max(-1.55, Math.min(1.55, state.elevation + dy * 0.008));
      }
      apply();
    });
    element.addEventListener("wheel", function (e) {
      e.preventDefault();
      state.distance *= Math.exp(Math.max(-100, Math.min(100, e.deltaY)) * 0.002);
      apply();
    }, { passive: false });
    element.addEventListener("dblclick", function () { reset(); apply(); });
    reset();
    this.apply = apply;
  }

  function toggle(id, object, render) {
    var box = document.getElementById(id);
    if (!box || !object) {
      if (box) box.disabled = true;
      return;
    }
    object.visible = box.checked;
    box.addEventListener("change", function () {
      object.visible = box.checked;
      render();
    });
  }

  function start() {
    var data = JSON.parse(document.getElementById("viewer-data").textContent);
    var container = document.getElementById("viewer");
    var cloud = decodeQuantized(data.points);
    var colors = decode(data.colors, Uint8Array);
    var voxels = decodeQuantized(data.voxels);
    var path = decode(data.path, Float32Array);
    var estimate = decode(data.estimate, Float32Array);
    var groundtruth = decode(data.groundtruth, Float32Array);
    var box = bounds([cloud, voxels, path, estimate, groundtruth]);
    var size = box.high.clone().sub(box.low);
    var extent = Math.max(size.x, size.y, size.z, 1e-3);
    var edge = data.voxel_size > 0 ? data.voxel_size : extent / 200;  // null when not finite

    var renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
    renderer.setPixelRatio(window.devicePixelRatio || 1);
    renderer.setSize(container.clientWidth, container.clientHeight);
    renderer.setClearColor(0x1b2029);
    container.appendChild(renderer.domElement);
    var scene = new THREE.Scene();
    var camera = new THREE.PerspectiveCamera(50, container.clientWidth / container.clientHeight,
                                             0.01, 1000);
    camera.up.set(0, 0, 1);

    var objects = {};
    if (cloud.length) {
      objects.cloud = makePoints(cloud, colors, Math.max(edge * 0.6, extent / 600));
    }
    if (voxels.length) {
      var voxelBox = bounds([voxels]);
      objects.voxels = makeVoxels(voxels, edge, voxelBox.low.z, voxelBox.high.z);
    }
    if (path.length) objects.path = makeLine(path, 0x3ddc84);
    if (estimate.length) objects.estimate = makeLine(estimate, 0xff4d4d);
    if (groundtruth.length) objects.groundtruth = makeLine(groundtruth, 0xf5f5f5);
    Object.keys(objects).forEach(function (k) { scene.add(objects[k]); });
    var grid = new THREE.GridHelper(extent * 1.2, 12, 0x59606b, 0x363c47);
    grid.rotation.x = Math.PI / 2;  // GridHelper lies in x-z; ours is x-y at the floor
    grid.position.set((box.low.x + box.high.x) / 2, (box.low.y + box.high.y) / 2, box.low.z);
    scene.add(grid);
    scene.add(new THREE.AxesHelper(Math.max(extent / 10, 0.1)));

    var pending = false;
    function render() {
      if (pending) return;
      pending = true;
      requestAnimationFrame(function () {
        pending = false;
        renderer.render(scene, camera);
        if (document.body.dataset.status === "loading") document.body.dataset.status = "ok";
      });
    }
    ["cloud", "voxels", "path", "estimate", "groundtruth"].forEach(function (k) {
      toggle("show-" + k, objects[k], render);
    });
    var view = new OrbitView(camera, renderer.domElement, render, {
      target: box.low.clone().add(box.high).multiplyScalar(0.5),
      azimuth: -Math.PI / 3,
      elevation: 0.6,
      distance: extent * 1.15,
    });
    window.addEventListener("resize", function () {
      renderer.setSize(container.clientWidth, container.clientHeight);
      camera.aspect = container.clientWidth / container.clientHeight;
      view.apply();
    });
    view.apply();
    var rect = container.getBoundingClientRect();
    document.body.dataset.viewRect = [Math.round(rect.left + window.scrollX),
      Math.round(rect.top + window.scrollY), Math.round(rect.width),
      Math.round(rect.height)].join(",");
  }

  try {
    start();
  } catch (e) {
    window.minemapReportError("3D view: " + (e && e.message ? e.message : e));
  }
})();
