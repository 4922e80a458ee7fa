"""report.html: one self-contained page (plotly.js inlined once, every image a data URI, no
network) with the report's tables, an interactive trace per run that zooms from the whole run
down to single rows, the energy per cycle and the Sankey diagrams.

A 15-hour trace at 1 Hz is 56,000 rows a series. The page carries every row (float32, base64)
and draws at most BUCKETS minimum/maximum pairs of the visible range: zooming in redraws
from the full data, so at a few minutes' width every row is on screen, while the overview
keeps each series' envelope (no peak is lost to decimation). Plain SVG traces: no WebGL, which
headless and remote browsers often lack."""
import base64
import html
import json
from pathlib import Path

import numpy as np

# The columns the interactive trace draws: (trace column, scale, legend, panel, style).
# Panels top to bottom: speed, SOC, voltages, battery current, wheel power. The reference is
# drawn after (on top of) the actual speed, the bus voltage after the terminal voltage.
SERIES = (
    ("v", 3.6, "actual v (km/h)", 1, {"color": "#6baed6", "width": 3}),
    ("v_ref", 3.6, "reference v_ref (km/h)", 1, {"color": "#d62728", "width": 1.3, "dash": "dash"}),
    ("soc", 100.0, "state of charge (%)", 2, {"color": "#2ca02c", "width": 2}),
    ("v_terminal", 1.0, "terminal voltage (V)", 3, {"color": "#fd8d3c", "width": 4}),
    ("v_bus", 1.0, "bus voltage (V)", 3, {"color": "#000000", "width": 1, "dash": "dot"}),
    ("i_batt", 1.0, "battery current (A)", 4, {"color": "#9467bd", "width": 1}),
    ("P_wheel", 1e-3, "power at the wheels (kW)", 5, {"color": "#8c564b", "width": 1}),
)
PANELS = ("speed (km/h)", "SOC (%)", "voltage (V)", "current (A)", "wheel power (kW)")
BUCKETS = 1500
TRACE_HEIGHT_PX = 900

STYLE = """
body { font-family: sans-serif; margin: 0 auto; max-width: 1200px; padding: 0 16px; color: #222; }
header { height: 64px; display: flex; align-items: center; border-bottom: 2px solid #08519c; }
h1 { font-size: 24px; margin: 0; }
h2 { margin-top: 32px; border-bottom: 1px solid #ccc; }
table { border-collapse: collapse; margin: 8px 0 16px; font-size: 13px; }
th, td { border: 1px solid #ccc; padding: 3px 8px; text-align: right; }
th:first-child, td:first-child { text-align: left; }
th { background: #f0f0f0; }
img { max-width: 100%; display: block; }
.note { color: #555; font-size: 13px; max-width: 900px; }
.trace { height: TRACE_HEIGHTpx; }
.cycles { height: 360px; }
#error { display: none; background: #fdd; border: 1px solid #c00; padding: 8px; }
""".replace("TRACE_HEIGHT", str(TRACE_HEIGHT_PX))

APP = r"""
(function () {
  function fail(msg) {
    document.body.dataset.error = msg;
    var e = document.getElementById('error');
    e.textContent = 'The interactive plots failed: ' + msg;
    e.style.display = 'block';
  }
  window.addEventListener('error', function (ev) { fail(String(ev.message)); });
  if (typeof Plotly === 'undefined') { fail('plotly.js did not load'); return; }
  var spec = JSON.parse(document.getElementById('report-data').textContent);

  function decode(b64) {
    var bin = atob(b64), bytes = new Uint8Array(bin.length);
    for (var i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
    return new Float32Array(bytes.buffer);
  }
  function lowerBound(a, x) {
    var lo = 0, hi = a.length;
    while (lo < hi) { var m = (lo + hi) >> 1; if (a[m] < x) lo = m + 1; else hi = m; }
    return lo;
  }
  // The rows of [x0, x1]; beyond 2*BUCKETS rows, each bucket's minimum and maximum in order.
  function decimate(x, y, scale, x0, x1, buckets) {
    var i0 = Math.max(lowerBound(x, x0) - 1, 0), i1 = Math.min(lowerBound(x, x1) + 1, x.length);
    var xs = [], ys = [], n = i1 - i0;
    if (n <= 2 * buckets) {
      for (var i = i0; i < i1; i++) { xs.push(x[i]); ys.push(y[i] * scale); }
      return [xs, ys];
    }
    for (var b = 0; b < buckets; b++) {
      var a = i0 + Math.floor(b * n / buckets), e = i0 + Math.floor((b + 1) * n / buckets);
      var lo = a, hi = a;
      for (var j = a; j < e; j++) {
        if (y[j] < y[lo] || y[lo] !== y[lo]) lo = j;
        if (y[j] > y[hi] || y[hi] !== y[hi]) hi = j;
      }
      var first = Math.min(lo, hi), second = Math.max(lo, hi);
      xs.push(x[first]); ys.push(y[first] * scale);
      if (second !== first) { xs.push(x[second]); ys.push(y[second] * scale); }
    }
    return [xs, ys];
  }

  function traceFigure(run) {
    var t = decode(run.time), hours = new Float32Array(t.length);
    for (var i = 0; i < t.length; i++) hours[i] = t[i] / 3600;
    var cols = run.series.map(function (s) { return decode(s.data); });
    var full = [hours[0], hours[hours.length - 1]];
    function data(x0, x1) {
      return run.series.map(function (s, k) {
        var d = decimate(hours, cols[k], s.scale, x0, x1, spec.buckets);
        return {x: d[0], y: d[1], name: s.name, type: 'scatter', mode: 'lines', line: s.line,
                yaxis: 'y' + (s.panel === 1 ? '' : s.panel), hoverinfo: 'x+y+name'};
      });
    }
    var layout = {margin: {l: 70, r: 20, t: 40, b: 50}, height: spec.trace_height,
                  hovermode: 'x', legend: {orientation: 'h', y: 1.0, yanchor: 'bottom', x: 0},
                  xaxis: {title: {text: 'time (h); drag to zoom, double-click for the whole run'},
                          range: full.slice(), showspikes: true, spikemode: 'across',
                          anchor: 'y' + spec.panels.length}};
    var n = spec.panels.length, gap = 0.035, h = (1 - gap * (n - 1)) / n;
    spec.panels.forEach(function (title, k) {
      var top = 1 - k * (h + gap);
      layout['yaxis' + (k ? k + 1 : '')] = {domain: [top - h, top], title: {text: title},
                                            anchor: 'x', fixedrange: false};
    });
    var div = document.getElementById(run.id + '-trace');
    var drawn = Plotly.newPlot(div, data(full[0], full[1]), layout, {responsive: true});
    return drawn.then(function () {
      div.on('plotly_relayout', function (ev) {
        var x0 = ev['xaxis.range[0]'], x1 = ev['xaxis.range[1]'];
        if (ev['xaxis.range']) { x0 = ev['xaxis.range'][0]; x1 = ev['xaxis.range'][1]; }
        if (ev['xaxis.autorange']) { x0 = full[0]; x1 = full[1]; }
        if (x0 === undefined) return;
        var d = data(x0, x1);
        Plotly.restyle(div, {x: d.map(function (s) { return s.x; }),
                             y: d.map(function (s) { return s.y; })});
      });
      // report.html#zoom=H0,H1 opens every trace zoomed to hours H0..H1 (a link to a moment).
      var zoom = /zoom=([0-9.eE+-]+),([0-9.eE+-]+)/.exec(window.location.hash);
      if (zoom) return Plotly.relayout(div, {'xaxis.range': [+zoom[1], +zoom[2]]});
    }).then(function () { points[run.id] = div.data[0].x.length; });
  }

  function cycleFigure(run) {
    var c = run.cycles, div = document.getElementById(run.id + '-cycles');
    var text = c.start_h.map(function (h, k) {
      return 'starts at ' + h.toFixed(2) + ' h, ' + c.km[k].toFixed(2) + ' km, SOC ' +
             c.soc0[k].toFixed(1) + ' %';
    });
    return Plotly.newPlot(div, [
      {x: c.index, y: c.wh_per_km, type: 'bar', name: 'Wh/km drawn from the OCV source',
       marker: {color: '#3182bd'}, text: text, hoverinfo: 'x+y+text', textposition: 'none'},
      {x: c.index, y: c.soc0, type: 'scatter', mode: 'lines+markers', yaxis: 'y2',
       name: "SOC at the cycle's start (%)", line: {color: '#2ca02c'}}],
      {margin: {l: 70, r: 70, t: 30, b: 50}, height: 360, legend: {orientation: 'h', y: 1.12},
       xaxis: {title: {text: 'cycle (1 = first)'}}, yaxis: {title: {text: 'Wh/km'}},
       yaxis2: {title: {text: 'SOC (%)'}, overlaying: 'y', side: 'right', range: [0, 105]}},
      {responsive: true});
  }

  var jobs = [], points = {};
  spec.runs.forEach(function (run) {
    if (run.time) jobs.push(traceFigure(run));
    if (run.cycles) jobs.push(cycleFigure(run));
  });
  Promise.all(jobs).then(function () {
    // Where each part landed, for the rendering test (tests/test_report_html.py).
    var rects = {};
    document.querySelectorAll('[data-part]').forEach(function (el) {
      var r = el.getBoundingClientRect();
      rects[el.dataset.part] = [r.left + window.scrollX, r.top + window.scrollY, r.width, r.height];
    });
    document.body.dataset.rendered = JSON.stringify({figures: jobs.length, rects: rects,
                                                     points: points});
  }, function (err) { fail(String(err)); });
})();
"""


def plotly_js():
    """plotly.js from the installed plotly package (inlined: the page needs no network)."""
    from plotly.offline import get_plotlyjs
    return get_plotlyjs()


def b64_f32(values):
    """An array as base64 of little-endian float32 (NaN kept: plotly leaves a gap there)."""
    return base64.b64encode(np.asarray(values, dtype="<f4").tobytes()).decode("ascii")


def png_uri(path):
    """A PNG file as a data URI."""
    return "data:image/png;base64," + base64.b64encode(Path(path).read_bytes()).decode("ascii")


def html_table(header, rows):
    """An HTML table; cells are escaped."""
    head = "".join(f"<th>{html.escape(str(h))}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in r) + "</tr>"
                   for r in rows)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def run_payload(run_id, trace, cyc):
    """The data one run's interactive figures draw (None parts when the trace is unusable)."""
    payload = {"id": run_id}
    if trace.rows >= 2:
        payload["time"] = b64_f32(trace["time"])
        payload["series"] = [{"name": label, "scale": scale, "panel": panel, "line": line,
                              "data": b64_f32(trace[key])}
                             for key, scale, label, panel, line in SERIES]
    if cyc:
        payload["cycles"] = {"index": [c.index + 1 for c in cyc],
                             "wh_per_km": [round(c.wh_per_km, 3) for c in cyc],
                             "soc0": [round(100 * c.soc0, 2) for c in cyc],
                             "start_h": [round(c.t0_s / 3600, 4) for c in cyc],
                             "km": [round(c.distance_km, 3) for c in cyc]}
    return payload


def run_section(run_id, name, parts):
    """One run's section: `parts` is a list of (kind, value): ("h3", text), ("p", text),
    ("trace", None), ("cycles", None), ("img", (png path, alt, part name)), ("table", (header, rows,
    part name)); "h3-html" is a heading of this page only, "h3-md" and "img-md" (report.md
    only) are skipped."""
    out = [f'<section id="{run_id}"><h2>{html.escape(name)}</h2>']
    for kind, value in parts:
        if kind in ("h3", "h3-html"):
            out.append(f"<h3>{html.escape(value)}</h3>")
        elif kind == "p":
            out.append(f'<p class="note">{html.escape(value)}</p>')
        elif kind == "trace":
            out.append(f'<div class="trace" id="{run_id}-trace" data-part="{run_id}-trace"></div>')
        elif kind == "cycles":
            out.append(f'<div class="cycles" id="{run_id}-cycles" '
                       f'data-part="{run_id}-cycles"></div>')
        elif kind == "img":
            path, alt, part = value
            out.append(f'<img src="{png_uri(path)}" alt="{html.escape(alt)}" '
                       f'data-part="{html.escape(part)}">')
        elif kind == "table":
            header, rows, part = value
            out.append(f'<div data-part="{html.escape(part)}">{html_table(header, rows)}</div>')
    out.append("</section>")
    return "\n".join(out)


def page(title, blocks, sections, payloads):
    """The whole page. `blocks`: (heading, html) pairs before the runs' sections."""
    spec = {"runs": payloads, "panels": PANELS, "buckets": BUCKETS,
            "trace_height": TRACE_HEIGHT_PX}
    data = json.dumps(spec, separators=(",", ":")).replace("</", "<\\/")
    parts = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
             f"<title>{html.escape(title)}</title>", f"<style>{STYLE}</style>",
             f"<script>{plotly_js()}</script>", "</head><body>",
             f'<header data-part="title"><h1>{html.escape(title)}</h1></header>',
             '<div id="error"></div>']
    for heading, body in blocks:
        parts += [f"<h2>{html.escape(heading)}</h2>", body]
    parts += sections
    parts += [f'<script type="application/json" id="report-data">{data}</script>',
              f"<script>{APP}</script>", "</body></html>"]
    return "\n".join(parts)
