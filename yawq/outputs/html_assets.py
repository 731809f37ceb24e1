"""The HTML report's own style sheet and script, inline in every page (no network,
no CDN): the layout (cells that do not wrap, tables that scroll) and what the page
does in a browser (sorting a table by its header, paging and filtering the segment
table, the links from an event row or a failing criterion to its zoom). Without
the script the page still reads: every row is shown, the links still jump."""

CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", Roboto, sans-serif; margin: 1.5em auto;
       max-width: 1500px; padding: 0 1em; color: #222; line-height: 1.4; }
h1 { font-size: 1.4em; word-break: break-all; }
h2 { font-size: 1.15em; margin-top: 1.6em; border-bottom: 1px solid #ddd; }
.scroll { overflow-x: auto; max-width: 100%; }
table { border-collapse: collapse; margin: 0.5em 0; font-size: 0.92em; }
th, td { border: 1px solid #ddd; padding: 0.25em 0.45em; text-align: left; white-space: nowrap; }
td.num, th.num { text-align: right; font-variant-numeric: tabular-nums; }
th { background: #f4f4f4; vertical-align: bottom; }
thead th { white-space: normal; max-width: 7.5em; }  /* headers may wrap, cells never */
table.sortable th { cursor: pointer; user-select: none; }
table.sortable th:hover { background: #e8e8e8; }
th[aria-sort="ascending"]::after { content: " ▲"; font-size: 0.75em; }
th[aria-sort="descending"]::after { content: " ▼"; font-size: 0.75em; }
tr[data-href] { cursor: pointer; }
tr[data-href]:hover td { background: #f3f0fa; }
dl { display: grid; grid-template-columns: max-content auto; gap: 0.2em 1.2em; }
dt { font-weight: 600; } dd { margin: 0; }
img { max-width: 100%; height: auto; border: 1px solid #eee; }
.swatch { display: inline-block; width: 0.9em; height: 0.9em; margin-right: 0.4em;
          vertical-align: -0.1em; border-radius: 2px; }
.under { background: #1f77b4; } .neutral { background: #2ca02c; }
.over { background: #d62728; } .undefined { background: #9e9e9e; }
.pass { color: #1a7f37; font-weight: 600; } .fail { color: #c62828; font-weight: 600; }
.warn { background: #fff8e1; border-left: 4px solid #f9a825; padding: 0.4em 0.8em; }
.note { color: #666; font-size: 0.9em; }
.bar { display: flex; width: 6em; height: 0.9em; border: 1px solid #ccc; }
.bar span { display: block; height: 100%; }
.controls { margin: 0.4em 0; display: flex; gap: 1.2em; align-items: center; flex-wrap: wrap; }
.controls label { white-space: nowrap; }
details.zoom { border: 1px solid #ddd; border-radius: 4px; margin: 0.4em 0; padding: 0 0.6em; }
details.zoom > summary { cursor: pointer; padding: 0.35em 0; white-space: nowrap;
                         overflow-x: auto; }
details.zoom:target { border-color: #8e7cc3; box-shadow: 0 0 0 2px #d3c6ec; }
code.cmd { display: block; background: #f6f6f6; padding: 0.4em 0.6em; overflow-x: auto;
           white-space: pre; }
.legend { display: flex; flex-wrap: wrap; gap: 0.3em 1.2em; font-size: 0.9em; margin: 0.4em 0; }
.legend span.k { display: inline-block; width: 1.6em; margin-right: 0.35em; vertical-align: middle; }
.legend span.line { height: 0; border-top: 2px solid; }
.legend span.dashed { height: 0; border-top: 2px dashed; }
.legend span.patch { height: 0.9em; }
.legend span.marker { width: auto; font-size: 0.8em; }
"""

#: sorting, the segment pager and filter, opening a zoom on a link to it
JS = """
(function () {
  "use strict";
  function val(td) {
    var v = td.getAttribute("data-v");
    return v === null || v === "" ? NaN : parseFloat(v);
  }
  function sortBy(table, i, th) {
    var asc = th.getAttribute("aria-sort") !== "ascending";
    Array.prototype.forEach.call(table.tHead.rows[0].cells, function (h) {
      h.removeAttribute("aria-sort");
    });
    th.setAttribute("aria-sort", asc ? "ascending" : "descending");
    var body = table.tBodies[0];
    var rows = Array.prototype.slice.call(body.rows);
    rows.sort(function (r1, r2) {
      var c1 = r1.cells[i], c2 = r2.cells[i];
      var x = val(c1), y = val(c2);
      if (c1.hasAttribute("data-v") || c2.hasAttribute("data-v")) {
        if (isNaN(x) || isNaN(y)) { return isNaN(x) - isNaN(y); }  // missing: last
        return asc ? x - y : y - x;
      }
      var d = c1.textContent.localeCompare(c2.textContent);
      return asc ? d : -d;
    });
    rows.forEach(function (r) { body.appendChild(r); });
    if (table.yawqPage) { table.yawqPage(0); }
  }
  document.querySelectorAll("table.sortable").forEach(function (table) {
    Array.prototype.forEach.call(table.tHead.rows[0].cells, function (th, i) {
      th.title = "sort";
      th.addEventListener("click", function () { sortBy(table, i, th); });
    });
  });
  var seg = document.getElementById("segments");
  if (seg) {
    var box = document.getElementById("segment-controls");
    var state = document.getElementById("seg-state");
    var min = document.getElementById("seg-min");
    var size = document.getElementById("seg-size");
    var info = document.getElementById("seg-info");
    var page = 0;
    box.hidden = false;
    seg.yawqPage = function (p) {
      var rows = Array.prototype.slice.call(seg.tBodies[0].rows);
      var want = state.value, least = parseFloat(min.value) || 0;
      var n = size.value === "all" ? Infinity : parseInt(size.value, 10);
      var hits = rows.filter(function (r) {
        return (!want || r.getAttribute("data-state") === want) &&
          parseFloat(r.cells[4].getAttribute("data-v")) >= least;
      });
      var pages = Math.max(1, Math.ceil(hits.length / n));
      page = Math.min(Math.max(p, 0), pages - 1);
      rows.forEach(function (r) { r.hidden = true; });
      hits.slice(page * n, (page + 1) * n).forEach(function (r) { r.hidden = false; });
      info.textContent = hits.length + " of " + rows.length + " segments, page " +
        (page + 1) + " of " + pages;
    };
    [state, min, size].forEach(function (el) {
      ["input", "change"].forEach(function (kind) {
        el.addEventListener(kind, function () { seg.yawqPage(0); });
      });
    });
    document.getElementById("seg-prev").addEventListener("click", function () {
      seg.yawqPage(page - 1);
    });
    document.getElementById("seg-next").addEventListener("click", function () {
      seg.yawqPage(page + 1);
    });
    seg.yawqPage(0);
  }
  function reveal() {
    var id = decodeURIComponent(location.hash.slice(1));
    var el = id && document.getElementById(id);
    if (el && el.tagName === "DETAILS") { el.open = true; el.scrollIntoView(); }
  }
  // Opened in the click's own handler, not after it: the same link clicked again
  // (no hashchange) opens a folded zoom, and nothing waits on a timer.
  function go(hash) {
    location.hash = hash;
    reveal();
  }
  document.querySelectorAll("tr[data-href]").forEach(function (tr) {
    tr.addEventListener("click", function (ev) {
      if (ev.target.closest("a")) { return; }
      go(tr.getAttribute("data-href"));
    });
  });
  document.querySelectorAll('a[href^="#event-"]').forEach(function (a) {
    a.addEventListener("click", function (ev) {
      ev.preventDefault();
      go(a.getAttribute("href"));
    });
  });
  window.addEventListener("hashchange", reveal);
  reveal();
})();
"""
