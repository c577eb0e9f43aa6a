// The preview page: upload (skipped when the server has the file's sha256), the stored
// volumes, and an orbit view rendered by POST v1/volumes/{id}/render — draft while dragging,
// the chosen preset on release; a newer render supersedes the one in flight.
import { api, ApiError, parseServerTiming, sha256Hex, upload } from './api.js';

const $ = (id) => document.getElementById(id);
const form = $('scene-form');
const view = $('view');
const fovYDeg = 40;

let volumes = [];
let selected = null;          // the volume JSON being viewed
const orbit = { yawDeg: 0, pitchDeg: 0, zoom: 1, center: [0, 0, 0], radius: 1 };
let frames = 0;               // images shown, for tests and the eye

// ---- errors: shown next to the control whose data-field the API's `field` names ----------
function clearErrors() {
  for (const el of document.querySelectorAll('.error')) { el.hidden = true; el.textContent = ''; }
}

function showError(e) {
  const field = e instanceof ApiError ? e.field : null;
  let best = null;
  for (const el of document.querySelectorAll('[data-field]')) {
    const f = el.dataset.field;
    const matches = field === f || field?.startsWith(`${f}.`) || field?.startsWith(`${f}[`);
    if (matches && (!best || f.length > best.dataset.field.length)) best = el;
  }
  const slot = best?.querySelector('.field-error') ?? $('error-top');
  const where = field && !best ? `${field}: ` : '';
  slot.textContent = `${where}${e.message}${e.code ? ` (${e.code})` : ''}`;
  slot.hidden = false;
}

// ---- the scene JSON of docs/SCENE.md from the controls and the orbit ----------------------
const round = (x) => Math.round(x * 1e4) / 1e4;
const rad = (deg) => (deg * Math.PI) / 180;
function rgb(hex) {
  return [1, 3, 5].map((i) => round(parseInt(hex.slice(i, i + 2), 16) / 255));
}

function camera() {
  const { yawDeg, pitchDeg, zoom, center, radius } = orbit;
  const distance = (radius / Math.sin(rad(fovYDeg / 2))) * zoom;
  const y = rad(yawDeg), p = rad(pitchDeg);
  const offset = [Math.cos(p) * Math.sin(y), Math.sin(p), Math.cos(p) * Math.cos(y)];
  return {
    position: center.map((c, i) => round(c + distance * offset[i])),
    look_at: center.map(round),
    up: [0, 1, 0],
    fov_y_deg: fovYDeg,
  };
}

function scene(quality) {
  const f = form.elements;
  const az = rad(+f.light_azimuth.value), el = rad(+f.light_elevation.value);
  const s = {
    volume: selected.id,
    camera: camera(),
    // The direction the light travels: from (azimuth, elevation) above the volume, downwards.
    lights: [{
      type: 'directional',
      direction: [-Math.cos(el) * Math.sin(az), -Math.sin(el), -Math.cos(el) * Math.cos(az)].map(round),
      color: rgb(f.light_color.value),
      intensity: +f.light_intensity.value,
    }],
    medium: { density_scale: round(10 ** +f.density_log.value), albedo: rgb(f.albedo.value), anisotropy: +f.anisotropy.value },
    quality,
    method: f.method.value,
    output: { width: Math.trunc(+f.width.value), height: Math.trunc(+f.height.value), format: 'png', exposure: +f.exposure.value },
  };
  if (!$('emission').hidden && f.emission_on.checked) {
    const mode = f.emission_mode.value;
    s.emission = { grid: f.emission_grid.value, mode, intensity: +f.emission_intensity.value };
    if (mode === 'color') s.emission.color = rgb(f.emission_color.value);
    else s.emission.temperature_scale = +f.emission_temperature_scale.value;
  }
  return s;
}

// ---- rendering: one request in flight; drafts wait for it, a preset render supersedes it ---
let controller = null;
let pendingDraft = false;
let shownUrl = null;

// An interactive draft (drag, wheel, slider) waits for the render in flight and then shows the
// latest state; any other render aborts the one in flight.
async function render(quality = form.elements.quality.value, { interactive = false } = {}) {
  if (!selected) return;
  if (interactive && controller) { pendingDraft = true; return; }
  pendingDraft = false;
  controller?.abort();
  const mine = (controller = new AbortController());
  const s = scene(quality);
  $('scene-json').textContent = JSON.stringify(s, null, 2);
  const started = performance.now();
  try {
    const response = await api(`v1/volumes/${selected.id}/render`, {
      method: 'POST', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify(s), signal: mine.signal,
    });
    const blob = await response.blob();
    if (mine !== controller) return;
    const ms = performance.now() - started;
    clearErrors();
    await showImage(blob);
    const passes = parseServerTiming(response.headers.get('Server-Timing'));
    const serverMs = passes.reduce((sum, p) => sum + p.ms, 0);
    $('render-time').textContent = `${ms.toFixed(0)} ms (passes ${serverMs.toFixed(0)} ms)`;
    $('cache').textContent = response.headers.get('X-Haze-AFM-Cache') ?? '–';
    $('frame-quality').textContent = `${quality}, ${s.method}, ${s.output.width}×${s.output.height}`;
    drawTiming(passes);
    document.body.dataset.frames = String(++frames);
    document.body.dataset.frameQuality = quality;
  } catch (e) {
    if (e.name === 'AbortError') return;
    if (mine === controller) showError(e instanceof ApiError ? e : new ApiError(0, 'network', e.message));
  } finally {
    if (mine === controller) {
      controller = null;
      if (pendingDraft) render('draft', { interactive: true });
    }
  }
}

function showImage(blob) {
  const url = URL.createObjectURL(blob);
  return new Promise((resolve) => {
    view.onload = view.onerror = () => {
      if (shownUrl) URL.revokeObjectURL(shownUrl);
      shownUrl = url;
      $('download').href = url;
      $('download').hidden = false;
      $('placeholder').hidden = true;
      resolve();
    };
    view.src = url;
  });
}

function drawTiming(passes) {
  const max = Math.max(...passes.map((p) => p.ms), 1e-3);
  $('timing').replaceChildren(...passes.map((p) => {
    const row = document.createElement('div');
    row.className = 'bar';
    const name = document.createElement('span');
    name.textContent = p.name;
    const bar = document.createElement('i');
    bar.style.width = `${(60 * p.ms) / max}%`;
    const ms = document.createElement('span');
    ms.textContent = `${p.ms.toFixed(1)} ms`;
    row.append(name, bar, ms);
    return row;
  }));
}

// ---- orbit (drag) and zoom (wheel) ---------------------------------------------------------
let drag = null;
let wheelTimer = null;

view.addEventListener('pointerdown', (e) => {
  drag = { x: e.clientX, y: e.clientY };
  view.setPointerCapture(e.pointerId);
  view.classList.add('dragging');
});
view.addEventListener('pointermove', (e) => {
  if (!drag) return;
  orbit.yawDeg -= (e.clientX - drag.x) * 0.4;
  orbit.pitchDeg = Math.max(-85, Math.min(85, orbit.pitchDeg + (e.clientY - drag.y) * 0.4));
  drag = { x: e.clientX, y: e.clientY };
  render('draft', { interactive: true });
});
const release = () => {
  if (!drag) return;
  drag = null;
  view.classList.remove('dragging');
  render();
};
view.addEventListener('pointerup', release);
view.addEventListener('pointercancel', release);
view.addEventListener('wheel', (e) => {
  e.preventDefault();
  orbit.zoom = Math.max(0.05, Math.min(20, orbit.zoom * Math.exp(e.deltaY * 0.001)));
  clearTimeout(wheelTimer);
  wheelTimer = setTimeout(() => { wheelTimer = null; render(); }, 300);
  render('draft', { interactive: true });
}, { passive: false });

// ---- controls: draft while a slider or colour moves, the preset when it is let go ----------
function showValues() {
  const f = form.elements;
  for (const input of form.querySelectorAll('input[type=range]')) {
    const out = input.parentElement.querySelector('output');
    out.textContent = input.name === 'density_log' ? round(10 ** +input.value) : input.value;
  }
  form.querySelector('[data-field="emission.color"]').hidden = f.emission_mode.value !== 'color';
  form.querySelector('[data-field="emission.temperature_scale"]').hidden = f.emission_mode.value !== 'blackbody';
}
form.addEventListener('input', (e) => {
  showValues();
  if (e.target.type === 'range' || e.target.type === 'color') render('draft', { interactive: true });
});
form.addEventListener('change', () => { showValues(); render(); });
form.addEventListener('submit', (e) => e.preventDefault());

// ---- volumes -----------------------------------------------------------------------------
const sizeText = (bytes) => (bytes < 1 << 20 ? `${(bytes / 1024).toFixed(1)} KiB` : `${(bytes / (1 << 20)).toFixed(1)} MiB`);

async function refreshList() {
  try {
    volumes = (await (await api('v1/volumes')).json()).volumes;
  } catch (e) {
    showError(e);
    return;
  }
  const rows = volumes.map((v) => {
    const tr = document.createElement('tr');
    tr.dataset.id = v.id;
    if (selected?.id === v.id) tr.className = 'selected';
    const id = document.createElement('td');
    id.textContent = v.id.slice(0, 10);
    id.title = v.id;
    const grids = document.createElement('td');
    grids.textContent = (v.grids ?? []).map((g) => g.name).join(', ');
    const size = document.createElement('td');
    size.textContent = sizeText(v.bytes);
    const actions = document.createElement('td');
    const show = document.createElement('button');
    show.type = 'button';
    show.textContent = 'view';
    show.onclick = () => select(v);
    const del = document.createElement('button');
    del.type = 'button';
    del.textContent = 'delete';
    del.onclick = () => remove(v);
    actions.append(show, ' ', del);
    tr.append(id, grids, size, actions);
    return tr;
  });
  $('volumes').tBodies[0].replaceChildren(...rows);
}

async function remove(v) {
  if (!confirm(`Delete volume ${v.id.slice(0, 10)}…?`)) return;
  try {
    await api(`v1/volumes/${v.id}`, { method: 'DELETE' });
  } catch (e) {
    showError(e);
  }
  if (selected?.id === v.id) {
    selected = null;
    controller?.abort();
    view.removeAttribute('src');
    $('placeholder').hidden = false;
    $('download').hidden = true;
  }
  await refreshList();
}

function select(v) {
  selected = v;
  const b = v.world_bounds;
  orbit.center = b ? b.min.map((lo, i) => (lo + b.max[i]) / 2) : [0, 0, 0];
  orbit.radius = b ? Math.hypot(...b.min.map((lo, i) => b.max[i] - lo)) / 2 || 1 : 1;
  Object.assign(orbit, { yawDeg: 0, pitchDeg: 0, zoom: 1 });
  const grids = v.emission_grids ?? [];
  $('emission').hidden = grids.length === 0;
  const gridSelect = form.elements.emission_grid;
  gridSelect.replaceChildren(...grids.map((name) => new Option(name, name)));
  for (const tr of $('volumes').tBodies[0].rows) tr.classList.toggle('selected', tr.dataset.id === v.id);
  render();
}

async function addFile(file) {
  clearErrors();
  const status = $('upload-status');
  const progress = $('upload-progress');
  try {
    status.textContent = `hashing ${file.name}…`;
    const id = await sha256Hex(file);
    let volume = null;
    if (id) {
      const known = await api(`v1/volumes/${id}`, {}, [404]);
      if (known.status !== 404) volume = await known.json();
    }
    if (volume) {
      status.textContent = `${file.name}: already stored, not uploaded`;
    } else {
      progress.hidden = false;
      progress.value = 0;
      status.textContent = `uploading ${file.name}…`;
      volume = await upload(file, (fraction) => { progress.value = fraction; });
      progress.value = 1;
      status.textContent = `${file.name}: uploaded`;
    }
    document.body.dataset.upload = status.textContent;
    await refreshList();
    select(volume);
  } catch (e) {
    status.textContent = `${file.name}: refused`;
    document.body.dataset.upload = status.textContent;
    showError(e);
  } finally {
    progress.hidden = true;
  }
}

$('file').addEventListener('change', (e) => {
  const file = e.target.files[0];
  e.target.value = '';
  if (file) addFile(file);
});
const drop = $('drop');
drop.addEventListener('dragover', (e) => { e.preventDefault(); drop.classList.add('over'); });
drop.addEventListener('dragleave', () => drop.classList.remove('over'));
drop.addEventListener('drop', (e) => {
  e.preventDefault();
  drop.classList.remove('over');
  const file = e.dataTransfer.files[0];
  if (file) addFile(file);
});
$('refresh').addEventListener('click', refreshList);
$('copy-scene').addEventListener('click', async () => {
  const text = $('scene-json').textContent;
  try {
    await navigator.clipboard.writeText(text);
  } catch {
    getSelection().selectAllChildren($('scene-json'));  // no clipboard outside secure contexts
  }
});

showValues();
refreshList();
