// deepref explore: displays the data that `deepref explore` computed (data.js
// sets window.DEEPREF_EXPLORE). Every number shown is a string written by the
// C++ command exactly as `deepref inspect` prints it; this file only lays them
// out. Text from the files (paths, channel, attribute and id-manifest names)
// reaches the page only through textContent, never as markup.
(function () {
  'use strict';

  const D = window.DEEPREF_EXPLORE;
  const $ = (id) => document.getElementById(id);
  const CH = ['R', 'G', 'B', 'A', 'Z'];
  const MODES = ['exact', 'legacy', 'subpixel', 'heat', 'diff'];

  // The command writes numbers as inspect prints them, space-separated; these
  // read them back only to draw (positions, heights), never to show.
  const vals = (text) => text.split(' ');
  function num(text) {
    if (/^-?inf$/.test(text)) return text[0] === '-' ? -Infinity : Infinity;
    return parseFloat(text);  // "nan" and "-nan" give NaN
  }
  // A sample's facts from its flags value and mask words.
  const isHard = (s) => (s.f & 1) === 1;
  const isMatte = (s) => (s.f & 2) === 2;
  const maskWords = (s) => [parseInt(s.m.slice(10, 18), 16), parseInt(s.m.slice(2, 10), 16)];  // sp1, sp2
  const GROUP_DIGITS = '0123456789ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz+/';
  const groupOf = (px, bit) => (px.sp === '' ? 0 : GROUP_DIGITS.indexOf(px.sp[bit]));

  function el(tag, cls, text) {
    const e = document.createElement(tag);
    if (cls) e.className = cls;
    if (text !== undefined && text !== null) e.textContent = String(text);
    return e;
  }

  if (!D || !Array.isArray(D.files) || D.files.length === 0) {
    $('px-title').textContent = 'No data: data.js is missing beside index.html';
    return;
  }

  const R = D.region;
  const state = { file: 0, mode: 'exact', other: D.files.length > 1 ? 1 : 0, sel: null, hover: null, sub: null };

  // ---------- pictures: base64 RGBA8 from the command, decoded once ----------
  const pictureCache = new Map();
  function decode(b64, w, h) {
    const bin = atob(b64);
    const bytes = new Uint8ClampedArray(bin.length);
    for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
    const c = document.createElement('canvas');
    c.width = w;
    c.height = h;
    c.getContext('2d').putImageData(new ImageData(bytes, w, h), 0, 0);
    return { canvas: c, bytes: bytes, w: w, h: h };
  }
  function picture(key, b64, w, h) {
    if (!pictureCache.has(key)) pictureCache.set(key, decode(b64, w, h));
    return pictureCache.get(key);
  }
  // Each subpixel flattened alone: 8x8 cells per pixel, top row = sy 7, coloured
  // as the command computed each subpixel group ("rrggbbaa").
  function subpixelPicture(f) {
    const key = 's' + f;
    if (pictureCache.has(key)) return pictureCache.get(key);
    const w = R.width * 8, h = R.height * 8;
    const bytes = new Uint8ClampedArray(w * h * 4);
    D.files[f].pixels.forEach((raw, i) => {
      const px = full(raw);
      if (!px) return;
      const colours = px.g.map((g) => [0, 2, 4, 6].map((k) => parseInt(g[2].slice(k, k + 2), 16)));
      const ox = (i % R.width) * 8, oy = Math.floor(i / R.width) * 8;
      for (let bit = 0; bit < 64; bit++) {
        const c = colours[groupOf(px, bit)];
        const o = ((oy + 7 - Math.floor(bit / 8)) * w + ox + (bit % 8)) * 4;
        bytes[o] = c[0]; bytes[o + 1] = c[1]; bytes[o + 2] = c[2]; bytes[o + 3] = c[3];
      }
    });
    const c = document.createElement('canvas');
    c.width = w;
    c.height = h;
    c.getContext('2d').putImageData(new ImageData(bytes, w, h), 0, 0);
    const pic = { canvas: c, bytes: bytes, w: w, h: h };
    pictureCache.set(key, pic);
    return pic;
  }
  function diffEntry() {
    const a = Math.min(state.file, state.other), b = Math.max(state.file, state.other);
    const d = D.diffs.find((x) => x.a === a && x.b === b);
    return d ? { d: d, sign: state.file === a ? 1 : -1 } : null;
  }
  function currentPicture() {
    const f = D.files[state.file];
    if (state.mode === 'subpixel') return subpixelPicture(state.file);
    if (state.mode === 'diff') {
      const e = diffEntry();
      if (e) return picture('d' + e.d.a + '_' + e.d.b, e.d.image, R.width, R.height);
    }
    const key = state.mode === 'legacy' ? 'legacy' : state.mode === 'heat' ? 'heat' : 'exact';
    return picture(key[0] + state.file, f.images[key], R.width, R.height);
  }

  // ---------- the image view ----------
  const view = $('view');
  const zoom = Math.max(1, Math.min(64, Math.floor(Math.min(536 / R.width, 520 / R.height))));
  view.width = R.width * zoom;
  view.height = R.height * zoom;

  function drawView() {
    const ctx = view.getContext('2d');
    ctx.clearRect(0, 0, view.width, view.height);
    ctx.imageSmoothingEnabled = false;
    ctx.drawImage(currentPicture().canvas, 0, 0, view.width, view.height);
    if (zoom >= 12) {  // pixel grid on magnified views
      ctx.strokeStyle = 'rgba(255,255,255,0.08)';
      ctx.lineWidth = 1;
      ctx.beginPath();
      for (let x = 1; x < R.width; x++) { ctx.moveTo(x * zoom + 0.5, 0); ctx.lineTo(x * zoom + 0.5, view.height); }
      for (let y = 1; y < R.height; y++) { ctx.moveTo(0, y * zoom + 0.5); ctx.lineTo(view.width, y * zoom + 0.5); }
      ctx.stroke();
    }
    drawLegend();
    placeCursor();
  }

  function placeCursor() {
    const c = $('cursor');
    if (!state.sel) { c.classList.add('hidden'); return; }
    c.classList.remove('hidden');
    const s = Math.max(zoom, 4);
    c.style.left = ((state.sel.x - R.x0) * zoom - (s - zoom) / 2 - 1) + 'px';
    c.style.top = ((state.sel.y - R.y0) * zoom - (s - zoom) / 2 - 1) + 'px';
    c.style.width = (s + 2) + 'px';
    c.style.height = (s + 2) + 'px';
  }

  function rampCanvas() {
    const c = document.createElement('canvas');
    c.width = 256;
    c.height = 1;
    const bin = atob(D.ramp);
    const img = new ImageData(256, 1);
    for (let i = 0; i < 256; i++) {
      img.data[i * 4] = bin.charCodeAt(i * 3);
      img.data[i * 4 + 1] = bin.charCodeAt(i * 3 + 1);
      img.data[i * 4 + 2] = bin.charCodeAt(i * 3 + 2);
      img.data[i * 4 + 3] = 255;
    }
    c.getContext('2d').putImageData(img, 0, 0);
    return c;
  }

  function drawLegend() {
    const L = $('legend');
    L.replaceChildren();
    const f = D.files[state.file];
    if (state.mode === 'heat' || state.mode === 'diff') {
      let lo = '0', hi, what;
      if (state.mode === 'heat') {
        hi = String(f.maxPerPixel);
        what = 'samples per pixel';
      } else {
        const e = diffEntry();
        if (!e) { L.append(el('span', 'error', 'Load two files to compare them.')); return; }
        hi = e.d.largest;
        what = 'max |difference| over R, G, B, A';
      }
      L.append(el('span', 'num', lo), rampCanvas(), el('span', 'num', hi), el('span', null, what));
    } else if (state.mode === 'subpixel') {
      L.append(el('span', null, 'each of the 64 subpixels flattened alone (deepref flatten --subpixels)'));
    } else if (state.mode === 'legacy') {
      L.append(el('span', null, 'legacy flatten: in-order over, masks and flags ignored (deepref flatten --legacy)'));
    } else {
      L.append(el('span', null, 'exact masked flatten (deepref flatten)'));
    }
  }

  function pixelAt(ev) {
    const rect = view.getBoundingClientRect();
    const x = Math.floor((ev.clientX - rect.left) * R.width / rect.width);
    const y = Math.floor((ev.clientY - rect.top) * R.height / rect.height);
    if (x < 0 || y < 0 || x >= R.width || y >= R.height) return null;
    return { x: x + R.x0, y: y + R.y0 };
  }
  // A pixel's data; the command writes an empty pixel as {n: 0}, its values once in emptyPixel.
  function pixelData(f, p) { return full(D.files[f].pixels[(p.y - R.y0) * R.width + (p.x - R.x0)]); }
  function full(px) { return px && px.n === 0 ? D.emptyPixel : px; }
  // A group's flattened value; "=" is the command's shorthand for the pixel's exact value.
  const groupValue = (px, g) => (g[1] === '=' ? px.e : g[1]);

  view.addEventListener('mousemove', (ev) => {
    const p = pixelAt(ev);
    if (!p) return;
    if (!state.hover || state.hover.x !== p.x || state.hover.y !== p.y) {
      state.hover = p;
      showHover(p);
      renderInspector(p);
    }
  });
  view.addEventListener('mouseleave', () => {
    state.hover = null;
    $('hover').textContent = '\u00a0';
    renderInspector(state.sel);
  });
  view.addEventListener('click', (ev) => {
    const p = pixelAt(ev);
    if (p) select(p);
    view.focus();
  });

  function showHover(p) {
    const px = pixelData(state.file, p);
    let t = '(' + p.x + ',' + p.y + ')  ';
    if (!px) t += 'outside the data window';
    else {
      const e = vals(px.e);
      t += px.n + (px.n === 1 ? ' sample' : ' samples') + '  exact R ' + e[0] + '  G ' + e[1] + '  B ' + e[2] + '  A ' + e[3];
    }
    $('hover').textContent = t;
  }

  function select(p, keepSub) {
    state.sel = p;
    if (!keepSub) state.sub = null;
    placeCursor();
    renderInspector(p);
    writeHash();
  }

  // ---------- the inspector ----------
  function renderInspector(p) {
    const title = $('px-title'), note = $('px-note');
    const flat = $('flat'), samplesBox = $('samples'), depth = $('depth'), subgrid = $('subgrid');
    flat.replaceChildren();
    samplesBox.replaceChildren();
    depth.replaceChildren();
    subgrid.replaceChildren();
    $('sp-info').replaceChildren(el('p', 'note', 'Click a subpixel to see which samples cover it and what it flattens to alone.'));
    if (!p) { title.textContent = 'No pixel selected'; note.textContent = 'Click a pixel of the image.'; return; }
    const f = D.files[state.file];
    const px = pixelData(state.file, p);
    title.dataset.x = p.x;
    title.dataset.y = p.y;
    const previewing = state.sel && (state.sel.x !== p.x || state.sel.y !== p.y);
    if (!px) {
      title.textContent = 'Pixel (' + p.x + ',' + p.y + ')';
      note.textContent = 'outside the data window of ' + f.path;
      return;
    }
    title.textContent = 'Pixel (' + p.x + ',' + p.y + '): ' + px.n + (px.n === 1 ? ' sample' : ' samples');
    note.textContent = previewing ? 'hovering; click to select' : f.path;

    // flattened values
    const head = el('tr');
    head.append(el('th', null, ''));
    for (const c of CH) head.append(el('th', null, c));
    const thead = el('thead');
    thead.append(head);
    const tbody = el('tbody');
    const row = (label, values, key) => {
      const tr = el('tr');
      tr.dataset.row = key;
      tr.append(el('td', null, label));
      values.forEach((v, i) => {
        const td = el('td', null, v);
        td.dataset.field = key + '-' + CH[i];
        td.title = v;
        tr.append(td);
      });
      tbody.append(tr);
    };
    row('exact', vals(px.e), 'exact');
    row('legacy', vals(px.l), 'legacy');
    if (state.mode === 'diff') {
      const e = diffEntry();
      if (e) {
        const i = (p.y - R.y0) * R.width + (p.x - R.x0);
        row('\u2212 other', vals((e.sign > 0 ? e.d.ab : e.d.ba)[i]).concat(['']), 'diff');
        tbody.lastChild.firstChild.title = 'exact flatten of this file minus that of ' + D.files[state.other].path;
      }
    }
    flat.append(thead, tbody);

    // samples front to back (stable by Z, ZBack), labelled with their stored index as inspect numbers them
    const order = px.s.map((s, i) => i);
    const key = (s) => [num(s.z), num(s.zb)].map((v) => (isNaN(v) ? Infinity : v));
    order.sort((i, j) => {
      const a = key(px.s[i]), b = key(px.s[j]);
      return (a[0] < b[0] ? -1 : a[0] > b[0] ? 1 : 0) || (a[1] < b[1] ? -1 : a[1] > b[1] ? 1 : 0) || i - j;
    });
    const covering = state.sub !== null ? new Set(px.g[groupOf(px, state.sub)][0]) : null;
    drawDepth(depth, px, order, covering);
    for (const i of order) samplesBox.append(sampleCard(px.s[i], i, covering));
    $('samples-title').textContent = px.n === 0 ? 'No samples' : 'Samples, front to back';
    drawSubgrid(subgrid, p, px);
    if (state.sub !== null) showSubpixel(px, state.sub);
  }

  function maskGrid(s) {
    const g = el('div', 'maskgrid');
    const words = maskWords(s);
    const maskBit = (bit) => (((bit < 32 ? words[0] : words[1]) >>> (bit % 32)) & 1) === 1;
    const empty = words[0] === 0 && words[1] === 0;
    if (empty) g.classList.add('all');
    for (let sy = 7; sy >= 0; sy--) {
      for (let sx = 0; sx < 8; sx++) {
        const bit = sy * 8 + sx;
        const c = el('span');
        if (!empty && maskBit(bit)) c.className = 'on';
        if (state.sub === bit) c.classList.add('hit');
        c.dataset.bit = bit;
        g.append(c);
      }
    }
    g.dataset.field = 'grid';
    return g;
  }

  function dlRow(dl, label, value, field) {
    dl.append(el('dt', null, label));
    const dd = el('dd', null, value);
    if (field) dd.dataset.field = field;
    dl.append(dd);
    return dd;
  }

  function sampleCard(s, i, covering) {
    const card = el('div', 'sample');
    card.dataset.index = i;
    if (covering) card.classList.add(covering.has(i) ? 'covers' : 'dimmed');
    const left = el('div');
    left.append(maskGrid(s), el('div', 'maskcap', s.cov));
    const right = el('div');
    const h = el('h4');
    const sw = el('span', 'swatch');
    sw.style.background = s.sw;
    h.append(sw, el('span', null, 'sample ' + i));
    if (isMatte(s)) h.append(el('span', 'tag matte', 'matte'));
    h.append(el('span', 'tag ' + (isHard(s) ? 'hard' : 'volume'), isHard(s) ? 'hard surface' : 'volumetric'));
    h.append(el('span', 'tag', s.pt ? 'point' : 'range'));
    right.append(h);
    const dl = el('dl');
    dlRow(dl, 'Z  ZBack', s.z + '  ' + s.zb + (s.pt ? '  (point)' : '  (range)'), 'depth');
    dlRow(dl, 'RGBA', s.rgba, 'rgba');
    (s.ids || []).forEach((id, k) => {
      dlRow(dl, id[0], id[1] + (id[2] !== null ? ' (' + id[2] + ')' : ''), 'id-' + k);
    });
    (s.aovs || []).forEach((a, k) => dlRow(dl, a[0], a[1], 'aov-' + k));
    dlRow(dl, 'flags', D.flagText[String(s.f)], 'flags');
    dlRow(dl, 'mask', s.m + ' (sp1 0x' + s.m.slice(10) + ', sp2 0x' + s.m.slice(2, 10) + ')', 'mask');
    dlRow(dl, 'share exact', s.ce, 'ce').title = 'this sample\u2019s part of the exact R G B A';
    dlRow(dl, 'share legacy', s.cl === undefined ? s.ce : s.cl, 'cl').title = 'this sample\u2019s part of the legacy R G B A';
    right.append(dl);
    card.append(left, right);
    return card;
  }

  // depth diagram: one lane per sample, front to back; points as bars, ranges as the
  // cumulative alpha a(z) over [Z, ZBack]: linear for hard surfaces, 1-(1-a)^x for volumes.
  const SVG = 'http://www.w3.org/2000/svg';
  function svg(tag, attrs) {
    const e = document.createElementNS(SVG, tag);
    for (const k in attrs) e.setAttribute(k, attrs[k]);
    return e;
  }
  function drawDepth(box, px, order, covering) {
    if (px.n === 0) { box.append(el('p', 'note', 'empty pixel')); return; }
    let lo = Infinity, hi = -Infinity, loText = '', hiText = '';
    const finite = (v) => (isFinite(v) ? v : null);
    for (const s of px.s) {
      const z = finite(num(s.z));
      if (z !== null && z < lo) { lo = z; loText = s.z; }
      const back = s.pt ? z : finite(num(s.zb));
      const backText = s.pt ? s.z : s.zb;
      if (back !== null && back > hi) { hi = back; hiText = backText; }
    }
    if (!isFinite(lo)) { box.append(el('p', 'note', 'no finite depths')); return; }
    if (!isFinite(hi)) { hi = lo; hiText = loText; }
    const W = 640, lane = 30, top = 6, left = 70, right = 14;
    const H = top + lane * order.length + 22;
    const span = hi > lo ? hi - lo : Math.max(Math.abs(lo) * 0.1, 1);
    const z0 = hi > lo ? lo - span * 0.04 : lo - span / 2, z1 = hi > lo ? hi + span * 0.04 : lo + span / 2;
    const X = (z) => left + (W - left - right) * (z - z0) / (z1 - z0);
    const root = svg('svg', { viewBox: '0 0 ' + W + ' ' + H, role: 'img', 'aria-label': 'samples along depth' });
    order.forEach((i, row) => {
      const s = px.s[i];
      const y0 = top + row * lane, base = y0 + lane - 3, height = lane - 6;
      root.append(svg('line', { x1: left, x2: W - right, y1: base + 0.5, y2: base + 0.5, class: 'lane' }));
      const label = svg('text', { x: 4, y: base - 3 });
      label.textContent = 'sample ' + i;
      root.append(label);
      const z = finite(num(s.z)), zb = finite(num(s.zb));
      if (z === null) return;
      const alpha = Math.min(1, Math.max(0, num(vals(s.rgba)[3]) || 0));
      const matte = isMatte(s), hard = isHard(s);
      const colour = matte ? 'none' : s.sw;
      const stroke = matte ? '#d9dce1' : (s.sw === '#000000' ? '#8d949e' : s.sw);
      const cls = (matte ? 'matte' : '') + (covering && covering.has(i) ? ' hit' : '');
      if (s.pt || zb === null) {
        root.append(svg('rect', { x: X(z) - 2, y: base - height * alpha, width: 4, height: Math.max(1, height * alpha),
          fill: colour, stroke: stroke, class: cls }));
      } else {
        const pts = [[X(z), base]];
        const steps = hard ? 1 : 24;
        for (let k = 0; k <= steps; k++) {
          const x = k / steps;
          const a = hard ? alpha * x : (alpha >= 1 ? (x > 0 ? 1 : 0) : 1 - Math.pow(1 - alpha, x));
          pts.push([X(z + (zb - z) * x), base - height * a]);
        }
        pts.push([X(zb), base]);
        root.append(svg('polygon', { points: pts.map((q) => q[0].toFixed(2) + ',' + q[1].toFixed(2)).join(' '),
          fill: colour, 'fill-opacity': matte ? 0 : 0.85, stroke: stroke, class: cls }));
      }
    });
    const ay = top + lane * order.length + 4;
    root.append(svg('line', { x1: left, x2: W - right, y1: ay, y2: ay, class: 'axis' }));
    const t0 = svg('text', { x: X(lo), y: ay + 14, 'text-anchor': 'middle' });
    t0.textContent = loText;
    root.append(t0);
    if (hi > lo) {
      const t1 = svg('text', { x: X(hi), y: ay + 14, 'text-anchor': 'middle' });
      t1.textContent = hiText;
      root.append(t1);
    }
    const tz = svg('text', { x: 4, y: ay + 14 });
    tz.textContent = 'depth';
    root.append(tz);
    box.append(root);
    box.append(el('p', 'note', 'Height: the part of the sample\u2019s alpha in front of each depth. Bars: points; ' +
      'straight ramps: hard surfaces (linear over [Z, ZBack]); curves: volumes (1 \u2212 (1 \u2212 alpha)^x); ' +
      'dashed: mattes.'));
  }

  function drawSubgrid(box, p, px) {
    const pic = subpixelPicture(state.file);
    const ox = (p.x - R.x0) * 8, oy = (p.y - R.y0) * 8;
    for (let row = 0; row < 8; row++) {
      const sy = 7 - row;
      for (let sx = 0; sx < 8; sx++) {
        const bit = sy * 8 + sx;
        const o = ((oy + row) * pic.w + ox + sx) * 4;
        const b = el('button');
        b.type = 'button';
        b.dataset.bit = bit;
        b.title = 'subpixel (' + sx + ',' + sy + ')';
        b.style.background = 'rgba(' + pic.bytes[o] + ',' + pic.bytes[o + 1] + ',' + pic.bytes[o + 2] + ',' +
          (pic.bytes[o + 3] / 255) + ')';
        if (state.sub === bit) b.className = 'selected';
        b.addEventListener('click', () => {
          state.sub = state.sub === bit ? null : bit;
          if (!state.sel || state.sel.x !== p.x || state.sel.y !== p.y) state.sel = p;
          select(p, true);
        });
        box.append(b);
      }
    }
  }

  function showSubpixel(px, bit) {
    const box = $('sp-info');
    box.replaceChildren();
    const g = px.g[groupOf(px, bit)];
    const sx = bit % 8, sy = Math.floor(bit / 8);
    box.append(el('div', null, 'Subpixel (' + sx + ',' + sy + '), bit ' + bit));
    const cov = el('div', 'mono', g[0].length === 0 ? 'covered by no sample' :
      'covered by sample' + (g[0].length === 1 ? ' ' : 's ') + g[0].join(', '));
    cov.dataset.field = 'sp-covering';
    box.append(cov);
    const gv = vals(groupValue(px, g));
    const v = el('div', 'mono', 'R ' + gv[0] + '  G ' + gv[1] + '  B ' + gv[2] + '  A ' + gv[3] + '  Z ' + gv[4]);
    v.dataset.field = 'sp-value';
    box.append(v);
    box.append(el('p', 'note', 'x from the left, y from the bottom of the pixel, as the mask bits count.'));
  }

  // ---------- file tabs, modes, file facts ----------
  function renderFiles() {
    const nav = $('files');
    nav.replaceChildren();
    D.files.forEach((f, i) => {
      const b = el('button', null, f.path.split('/').pop());
      b.type = 'button';
      b.title = f.path;
      b.setAttribute('aria-pressed', String(i === state.file));
      b.addEventListener('click', () => { state.file = i; if (state.other === i) state.other = (i + 1) % D.files.length; refresh(); });
      nav.append(b);
    });
    const sel = $('diff-other');
    sel.replaceChildren();
    D.files.forEach((f, i) => {
      if (i === state.file) return;
      const o = el('option', null, f.path.split('/').pop());
      o.value = i;
      if (i === state.other) o.selected = true;
      sel.append(o);
    });
    $('diff-pick').classList.toggle('hidden', state.mode !== 'diff' || D.files.length < 2);
    for (const b of document.querySelectorAll('#modes button')) {
      b.setAttribute('aria-pressed', String(b.dataset.mode === state.mode));
      if (b.dataset.mode === 'diff') b.disabled = D.files.length < 2;
    }
    const body = $('file-body');
    body.replaceChildren();
    const dl = el('dl');
    const row = (k, v) => { dl.append(el('dt', null, k), el('dd', null, v)); };
    const box = (b) => '(' + b[0] + ',' + b[1] + ')-(' + b[2] + ',' + b[3] + ')';
    const f = D.files[state.file];
    row('path', f.path);
    row('data window', box(f.dataWindow));
    row('display window', box(f.displayWindow));
    row('shown', box([R.x0, R.y0, R.x1, R.y1]) + ', ' + f.samples + ' samples, at most ' + f.maxPerPixel + ' per pixel');
    row('channels', f.channels.map((c) => c[0] + ' ' + c[1]).join(', '));
    for (const a of f.attributes) row(a[0], a[1]);
    body.append(dl);
  }
  $('diff-other').addEventListener('change', (ev) => { state.other = Number(ev.target.value); refresh(); });
  for (const b of document.querySelectorAll('#modes button'))
    b.addEventListener('click', () => { state.mode = b.dataset.mode; refresh(); });

  function refresh() {
    renderFiles();
    drawView();
    renderInspector(state.hover || state.sel);
    writeHash();
  }

  // ---------- keyboard and URL fragment ----------
  document.addEventListener('keydown', (ev) => {
    if (ev.target && (ev.target.tagName === 'SELECT' || ev.target.tagName === 'INPUT')) return;
    const step = ev.shiftKey ? 8 : 1;
    const moves = { ArrowLeft: [-step, 0], ArrowRight: [step, 0], ArrowUp: [0, -step], ArrowDown: [0, step] };
    if (moves[ev.key]) {
      ev.preventDefault();
      const s = state.sel || { x: R.x0, y: R.y0 };
      const x = Math.min(R.x1, Math.max(R.x0, s.x + moves[ev.key][0]));
      const y = Math.min(R.y1, Math.max(R.y0, s.y + moves[ev.key][1]));
      state.hover = null;
      select({ x: x, y: y });
      return;
    }
    const keys = { e: 'exact', l: 'legacy', s: 'subpixel', h: 'heat', d: 'diff' };
    const m = keys[ev.key.toLowerCase()];
    if (m && !ev.ctrlKey && !ev.metaKey && !ev.altKey && (m !== 'diff' || D.files.length > 1)) {
      state.mode = m;
      refresh();
    }
  });

  let writingHash = false;
  function writeHash() {
    const parts = ['file=' + state.file, 'view=' + state.mode];
    if (state.mode === 'diff') parts.push('other=' + state.other);
    if (state.sel) parts.push('x=' + state.sel.x, 'y=' + state.sel.y);
    if (state.sub !== null) parts.push('sub=' + state.sub);
    const h = '#' + parts.join('&');
    if (location.hash !== h) {
      writingHash = true;
      history.replaceState(null, '', h);
      writingHash = false;
    }
  }
  function readHash() {
    const q = {};
    for (const kv of location.hash.replace(/^#/, '').split('&')) {
      const i = kv.indexOf('=');
      if (i > 0) q[kv.slice(0, i)] = kv.slice(i + 1);
    }
    const int = (v) => (/^-?\d+$/.test(v || '') ? parseInt(v, 10) : null);
    const f = int(q.file);
    if (f !== null && f >= 0 && f < D.files.length) state.file = f;
    if (MODES.includes(q.view) && (q.view !== 'diff' || D.files.length > 1)) state.mode = q.view;
    const o = int(q.other);
    if (o !== null && o >= 0 && o < D.files.length && o !== state.file) state.other = o;
    if (state.other === state.file) state.other = (state.file + 1) % D.files.length;
    const x = int(q.x), y = int(q.y);
    state.sel = x !== null && y !== null && x >= R.x0 && x <= R.x1 && y >= R.y0 && y <= R.y1 ? { x: x, y: y } : null;
    const s = int(q.sub);
    state.sub = state.sel && s !== null && s >= 0 && s < 64 ? s : null;
  }
  window.addEventListener('hashchange', () => { if (!writingHash) { readHash(); refresh(); } });

  $('footer').textContent = D.tool + ' \u00b7 every value computed by the deep library and printed as deepref inspect prints it';
  readHash();
  refresh();
})();
