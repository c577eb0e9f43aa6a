// The HTTP API as the page uses it: relative URLs, the bearer token from sessionStorage (asked
// for when a call gets 401, sent only as an Authorization header), and the API's error JSON.

const tokenKey = 'haze.token';

// An API refusal: the server's {"error": {"code", "message", "field"}}, or a network failure.
export class ApiError extends Error {
  constructor(status, code, message, field) {
    super(message);
    this.status = status;
    this.code = code;
    this.field = field ?? null;
  }
}

function authHeaders() {
  const token = sessionStorage.getItem(tokenKey);
  return token ? { Authorization: `Bearer ${token}` } : {};
}

// Shows the token dialog; resolves true when a token was entered, false when cancelled.
function askToken() {
  const dialog = document.getElementById('token-dialog');
  const input = dialog.querySelector('input[name=token]');
  input.value = '';
  return new Promise((resolve) => {
    dialog.addEventListener('close', () => {
      const ok = dialog.returnValue === 'ok' && input.value !== '';
      if (ok) sessionStorage.setItem(tokenKey, input.value);
      input.value = '';
      resolve(ok);
    }, { once: true });
    dialog.showModal();
  });
}

async function errorOf(status, text) {
  try {
    const e = JSON.parse(text).error;
    if (e && e.message) return new ApiError(status, e.code, e.message, e.field);
  } catch { /* not the API's JSON: a proxy's page, say */ }
  return new ApiError(status, 'http_error', `HTTP ${status}`, null);
}

// Only one token prompt at a time; concurrent 401s wait for it.
let pendingAsk = null;
async function reauthorize() {
  sessionStorage.removeItem(tokenKey);
  pendingAsk ??= askToken().finally(() => { pendingAsk = null; });
  return pendingAsk;
}

// fetch() with the token; a 401 asks for a token and retries. Non-2xx becomes an ApiError
// unless `accept` lists the status (GET /v1/volumes/{id} accepts 404).
export async function api(path, options = {}, accept = []) {
  for (;;) {
    const response = await fetch(path, { ...options, headers: { ...options.headers, ...authHeaders() } });
    if (response.status === 401 && await reauthorize()) continue;
    if (response.ok || accept.includes(response.status)) return response;
    throw await errorOf(response.status, await response.text());
  }
}

// POST /v1/volumes through XMLHttpRequest for its upload progress; resolves to the volume JSON.
export async function upload(file, onProgress) {
  for (;;) {
    const xhr = new XMLHttpRequest();
    const done = new Promise((resolve, reject) => {
      xhr.onload = () => resolve();
      xhr.onerror = () => reject(new ApiError(0, 'network', 'the upload failed (network error or connection closed)'));
    });
    xhr.open('POST', 'v1/volumes');
    xhr.setRequestHeader('Content-Type', 'application/octet-stream');
    for (const [k, v] of Object.entries(authHeaders())) xhr.setRequestHeader(k, v);
    xhr.upload.onprogress = (e) => { if (e.lengthComputable) onProgress(e.loaded / e.total); };
    xhr.send(file);
    await done;
    if (xhr.status === 401 && await reauthorize()) continue;
    if (xhr.status === 200 || xhr.status === 201) return JSON.parse(xhr.responseText);
    throw await errorOf(xhr.status, xhr.responseText);
  }
}

// The SHA-256 of a file as 64 hex digits, or null where Web Crypto is unavailable (a page
// served over plain HTTP from another host is not a secure context) or the file too large.
export async function sha256Hex(file) {
  if (!globalThis.crypto?.subtle) return null;
  try {
    const digest = await crypto.subtle.digest('SHA-256', await file.arrayBuffer());
    return [...new Uint8Array(digest)].map((b) => b.toString(16).padStart(2, '0')).join('');
  } catch {
    return null;
  }
}

// "load;dur=3.88, camera;dur=55.84" -> [{name: "load", ms: 3.88}, ...]
export function parseServerTiming(header) {
  if (!header) return [];
  return header.split(',').map((entry) => {
    const [name, ...params] = entry.trim().split(';');
    const dur = params.map((p) => p.trim()).find((p) => p.startsWith('dur='));
    return { name, ms: dur ? Number(dur.slice(4)) : 0 };
  }).filter((p) => p.name);
}
