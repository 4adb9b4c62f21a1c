"""report.html's animated 3-D view: inline HTML, CSS and JavaScript, nothing fetched.

The data is :func:`dancebench.report.animation.payload` in a ``<script type="application/json">``
element; the script draws one canvas per panel (the commanded dance, then each engine) with a
shared clock: play/pause, a scrubber with the key-poses ticked (K1, K2, ... the Table 1 pose
numbers) and each engine's fall marked, links drawn red while they collide, drag to turn the
camera. It starts playing when the page opens.
"""

from __future__ import annotations

import html
import json

CSS = """
.player { margin: 1em 0; }
.player .stage { display: flex; flex-wrap: wrap; gap: 0.5em; }
.player figure { flex: 1 1 170px; max-width: 320px; margin: 0; }
.player canvas { width: 100%; height: auto; aspect-ratio: 4 / 5; display: block;
                 background: #fbfbf8; border: 1px solid #ddd; touch-action: pan-y; cursor: grab; }
.player figcaption { font-size: 0.8em; }
.player .controls { display: flex; align-items: center; gap: 0.6em; margin-top: 0.6em; }
.player button { font: inherit; min-width: 5.5em; padding: 0.2em 0.6em; }
.player input[type=range] { flex: 1 1 auto; min-width: 0; width: 100%; margin: 0; }
.player .clock { font-variant-numeric: tabular-nums; min-width: 4.5em; text-align: right; }
.player .ticks { position: relative; height: 2.4em; margin: 0 0 0 0; font-size: 0.7em; }
.player .tick { position: absolute; top: 0; border-left: 1px solid #777; height: 0.8em; }
.player .tick span { position: absolute; top: 0.8em; left: -0.6em; color: #555;
                     white-space: nowrap; }
.player .fall { border-left: 2px solid #D55E00; height: 2.2em; }
.player .fall span { color: #D55E00; top: 1.5em; white-space: nowrap; }
.player .legend { font-size: 0.8em; color: #444; }
"""

SCRIPT = r"""
(function () {
  "use strict";
  var root = document.getElementById("nao-player");
  var data = JSON.parse(document.getElementById("nao-player-data").textContent);
  function decode(text, Kind) {
    var raw = atob(text), bytes = new Uint8Array(raw.length);
    for (var i = 0; i < raw.length; i++) bytes[i] = raw.charCodeAt(i);
    return new Kind(bytes.buffer);
  }
  var P = data.points.length, F = data.frames, duration = (F - 1) / data.fps;
  var colours = {commanded: "#000000", pybullet: "#0072B2", mujoco: "#D55E00", dart: "#009E73"};
  var spare = ["#CC79A7", "#E69F00", "#56B4E9"];
  var panels = data.panels.map(function (p, k) {
    return {name: p.name, label: p.label, fall: p.fall_s, end: p.end_s,
            xyz: decode(p.points, Int16Array), hit: decode(p.colliding, Uint16Array),
            colour: colours[p.name] || spare[k % spare.length]};
  });
  var stage = root.querySelector(".stage");
  panels.forEach(function (p) {
    var fig = document.createElement("figure");
    var canvas = document.createElement("canvas");
    canvas.width = 320; canvas.height = 400;
    canvas.setAttribute("aria-label", "the robot, " + p.label);
    var cap = document.createElement("figcaption");
    cap.innerHTML = '<strong style="color:' + p.colour + '">\u25a0 ' + p.name + "</strong> " +
      p.label.replace(p.name, "").replace(/^,\s*/, "");
    fig.appendChild(canvas); fig.appendChild(cap); stage.appendChild(fig);
    p.canvas = canvas; p.ctx = canvas.getContext("2d");
  });
  var button = root.querySelector("button"), slider = root.querySelector("input");
  var clock = root.querySelector(".clock"), ticks = root.querySelector(".ticks");
  slider.max = String(F - 1);
  data.keyposes.forEach(function (kp) {
    var tick = document.createElement("div");
    tick.className = "tick"; tick.style.left = (100 * kp[0] / duration) + "%";
    tick.title = "key-pose " + kp[1] + " at " + kp[0].toFixed(2) + " s";
    tick.innerHTML = "<span>K" + kp[1] + "</span>"; ticks.appendChild(tick);
  });
  var falls = {};  // one mark per fall time, naming every engine that falls then
  panels.forEach(function (p) {
    if (p.fall === null) return;
    var key = p.fall.toFixed(2);
    (falls[key] = falls[key] || []).push(p.name);
  });
  Object.keys(falls).forEach(function (key, k) {
    var tick = document.createElement("div"), names = falls[key];
    tick.className = "tick fall"; tick.style.left = (100 * Number(key) / duration) + "%";
    tick.title = names.join(", ") + (names.length > 1 ? " fall" : " falls") + " at " + key + " s";
    tick.innerHTML = "<span>" + (Number(key) / duration > 0.6 ? "fall ←" : "→ fall") +
      " " + names.join(", ") + "</span>";
    if (Number(key) / duration > 0.6) tick.querySelector("span").style.left = "auto";
    if (Number(key) / duration > 0.6) tick.querySelector("span").style.right = "0.3em";
    tick.style.top = (k % 2) * 0.2 + "em";
    ticks.appendChild(tick);
  });
  function thinTicks() {  // label every k-th key-pose so labels never overlap (phones)
    var marks = ticks.querySelectorAll(".tick:not(.fall) span");
    var room = ticks.clientWidth / Math.max(marks.length, 1);
    var every = Math.max(1, Math.ceil(26 / Math.max(room, 1)));
    marks.forEach(function (m, k) { m.style.display = k % every ? "none" : ""; });
  }
  thinTicks();
  window.addEventListener("resize", thinTicks);
  var azimuth = -0.6, elevation = 0.25, frame = 0, playing = true, last = null;
  function draw() {
    var ca = Math.cos(azimuth), sa = Math.sin(azimuth);
    var ce = Math.cos(elevation), se = Math.sin(elevation);
    panels.forEach(function (p) {
      var ctx = p.ctx, w = p.canvas.width, h = p.canvas.height, s = h / 0.75;
      var base = frame * P * 3, xyz = p.xyz;
      var cx = xyz[base + 2 * 3] / 1000, cy = xyz[base + 2 * 3 + 1] / 1000;  // torso
      function project(x, y, z) {
        var dx = x - cx, dy = y - cy, rx = ca * dx - sa * dy, ry = sa * dx + ca * dy;
        return [w / 2 - s * ry, h * 0.9 - s * (z * ce - rx * se), rx];
      }
      ctx.clearRect(0, 0, w, h);
      ctx.lineWidth = 1; ctx.strokeStyle = "#d9d9d0";
      var g0x = Math.round(cx * 10) / 10, g0y = Math.round(cy * 10) / 10;
      for (var g = -4; g <= 4; g++) {
        var a = project(g0x + g / 10, g0y - 0.4, 0), b = project(g0x + g / 10, g0y + 0.4, 0);
        var c = project(g0x - 0.4, g0y + g / 10, 0), d = project(g0x + 0.4, g0y + g / 10, 0);
        ctx.beginPath(); ctx.moveTo(a[0], a[1]); ctx.lineTo(b[0], b[1]);
        ctx.moveTo(c[0], c[1]); ctx.lineTo(d[0], d[1]); ctx.stroke();
      }
      var pts = [];
      for (var i = 0; i < P; i++) {
        pts.push(project(xyz[base + 3 * i] / 1000, xyz[base + 3 * i + 1] / 1000,
                         xyz[base + 3 * i + 2] / 1000));
      }
      var mask = p.hit[frame], order = data.segments.slice();
      order.sort(function (u, v) {
        return (pts[u[0]][2] + pts[u[1]][2]) - (pts[v[0]][2] + pts[v[1]][2]);
      });
      ctx.lineCap = "round";
      order.forEach(function (seg) {
        var hit = (mask >> seg[2]) & 1;
        ctx.strokeStyle = hit ? "#E4003A" : p.colour;
        ctx.globalAlpha = hit || seg[3] ? 1.0 : 0.55;
        ctx.lineWidth = hit ? 9 : 6;
        ctx.beginPath(); ctx.moveTo(pts[seg[0]][0], pts[seg[0]][1]);
        ctx.lineTo(pts[seg[1]][0], pts[seg[1]][1]); ctx.stroke();
      });
      ctx.globalAlpha = 1.0;
      var head = pts[0], headHit = (mask >> 1) & 1;
      ctx.fillStyle = headHit ? "#E4003A" : p.colour;
      ctx.beginPath(); ctx.arc(head[0], head[1] - 0.045 * s, 0.045 * s, 0, 2 * Math.PI); ctx.fill();
      var t = frame / data.fps;
      ctx.font = "bold 22px system-ui, sans-serif"; ctx.fillStyle = "#333";
      ctx.fillText(p.name, 10, 28);
      ctx.font = "20px system-ui, sans-serif";
      if (p.fall !== null && t >= p.fall) {
        ctx.fillStyle = "#D55E00"; ctx.fillText("fell at " + p.fall.toFixed(2) + " s", 10, 54);
      }
      if (t > p.end + 1e-6) {
        ctx.fillStyle = "#555";
        ctx.fillText("replay stopped at " + p.end.toFixed(2) + " s", 10, 80);
      }
      if (mask) { ctx.fillStyle = "#E4003A"; ctx.fillText("self-collision", 10, h - 12); }
    });
    clock.textContent = (frame / data.fps).toFixed(2) + " s";
    slider.value = String(frame);
  }
  function tickFrame(now) {
    if (playing) {
      if (last === null) last = now;
      var advance = Math.floor((now - last) * data.fps / 1000);
      if (advance > 0) { frame = (frame + advance) % F; last += advance * 1000 / data.fps; draw(); }
    }
    window.requestAnimationFrame(tickFrame);
  }
  button.addEventListener("click", function () {
    playing = !playing; last = null; button.textContent = playing ? "Pause" : "Play";
  });
  slider.addEventListener("input", function () { frame = Number(slider.value); draw(); });
  panels.forEach(function (p) {
    var dragging = null;
    p.canvas.addEventListener("pointerdown", function (e) { dragging = e.clientX; });
    window.addEventListener("pointerup", function () { dragging = null; });
    p.canvas.addEventListener("pointermove", function (e) {
      if (dragging === null) return;
      azimuth += (e.clientX - dragging) / 120; dragging = e.clientX; draw();
    });
  });
  draw();
  window.requestAnimationFrame(tickFrame);
})();
"""


def player_html(payload: dict) -> str:
    """The view as an HTML fragment (data, controls and script inline)."""
    data = json.dumps(payload, separators=(",", ":")).replace("</", "<\\/")
    return (
        '<div class="player" id="nao-player">'
        '<div class="stage"></div>'
        '<div class="controls"><button type="button">Pause</button>'
        '<input type="range" min="0" value="0" step="1" aria-label="time">'
        '<span class="clock">0.00 s</span></div><div class="ticks"></div>'
        '<p class="legend">Stick figures: one line per link; the left side solid, the right '
        'side lighter; <strong style="color:#E4003A">red</strong> links collide with another '
        "link at that moment. Ticks K1, K2, ...: the key-poses (Table 1's pose numbers). Drag a "
        "figure to turn the camera.</p>"
        f'<script type="application/json" id="nao-player-data">{data}</script>'
        f"<script>{SCRIPT}</script></div>"
    )


def fallback_text() -> str:
    """What report.md says instead (Markdown cannot animate)."""
    return html.escape("The animated view of the robot dancing is in report.html; "
                       "`dancebench video RUN_DIR` renders it as an MP4.")  # fmt: skip
