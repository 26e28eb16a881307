// Opens tools/web/view/index.html?file=FILE in headless Chromium (SwiftShader
// WebGL) over the DevTools protocol, waits until the page has written its
// result, and prints it (JSON); the rendered frame goes to SCREENSHOT.png.
// Exit 1 unless three.js took every texture of every material with its own
// levels (compressed, more than one level, no runtime mips), the anisotropy
// extension is active on each and the planes were drawn. Usage: node browser.js URL [SCREENSHOT.png]
const { spawn } = require('child_process');
const http = require('http');
const fs = require('fs');
const os = require('os');
const path = require('path');
const WebSocket = require('ws');

const [url, screenshot] = process.argv.slice(2);
const profile = fs.mkdtempSync(path.join(os.tmpdir(), 'matmip-chromium-'));
const chrome = spawn('chromium', [
  '--headless=new', '--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader',
  // Port 0: Chromium binds a free port and writes it to DevToolsActivePort in
  // its profile, so browsers running side by side never drive each other's page.
  '--remote-debugging-port=0', `--user-data-dir=${profile}`, '--window-size=256,256', 'about:blank',
], { stdio: 'ignore' });

const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
const getJson = (u) => new Promise((resolve, reject) => {
  http.get(u, (res) => {
    let body = '';
    res.on('data', (c) => (body += c));
    res.on('end', () => { try { resolve(JSON.parse(body)); } catch (e) { reject(e); } });
  }).on('error', reject);
});

async function main() {
  let targets = null;
  for (let i = 0; i < 100 && !targets; i++) {
    try {
      const port = fs.readFileSync(path.join(profile, 'DevToolsActivePort'), 'utf8').split('\n')[0];
      targets = await getJson(`http://127.0.0.1:${port}/json`);
    } catch { await sleep(100); }
  }
  const page = targets.find((t) => t.type === 'page');
  const socket = new WebSocket(page.webSocketDebuggerUrl);
  await new Promise((r) => socket.on('open', r));
  let id = 0;
  const pending = new Map();
  socket.on('message', (m) => {
    const msg = JSON.parse(m);
    if (pending.has(msg.id)) { pending.get(msg.id)(msg.result); pending.delete(msg.id); }
  });
  const send = (method, params = {}) => new Promise((resolve) => {
    id += 1;
    pending.set(id, resolve);
    socket.send(JSON.stringify({ id, method, params }));
  });
  await send('Page.enable');
  await send('Page.navigate', { url });
  let text = 'loading';
  for (let i = 0; i < 600 && text === 'loading'; i++) {
    await sleep(100);
    const r = await send('Runtime.evaluate', {
      expression: "document.getElementById('result') ? document.getElementById('result').textContent : 'loading'",
      returnByValue: true,
    });
    text = (r && r.result && r.result.value) || 'loading';
  }
  const result = JSON.parse(text);
  if (result.png) {
    if (screenshot) {
      fs.writeFileSync(screenshot, Buffer.from(result.png.split(',')[1], 'base64'));
    }
    delete result.png;
  }
  console.log(JSON.stringify(result));
  socket.close();
  return problems(result);
}

/// What is wrong with a page's result, one line each.
function problems(result) {
  if (result.error) return [result.error];
  const found = [];
  for (const material of result.materials) {
    for (const [slot, t] of Object.entries(material.textures)) {
      if (!t) continue;
      if (!t.compressed || t.levels < 2 || t.generateMipmaps) {
        found.push(`${material.name} ${slot}: compressed ${t.compressed}, ${t.levels} levels, runtime mips ${t.generateMipmaps}`);
      }
    }
    if (!(material.anisotropy > 0)) found.push(`${material.name}: material.anisotropy is ${material.anisotropy}`);
  }
  if (!(result.litPixels > 0.05)) found.push(`only ${result.litPixels} of the frame is lit`);
  return found;
}

main()
  .then((found) => {
    for (const p of found) console.error(`browser check: ${p}`);
    process.exitCode = found.length ? 1 : 0;
  })
  .catch((e) => {
    console.error(`browser check: ${e}`);
    process.exitCode = 1;
  })
  .finally(() => {
    chrome.on('exit', () => {
      try {
        fs.rmSync(profile, { recursive: true, force: true, maxRetries: 20, retryDelay: 100 });
      } catch {
        // Chromium's helpers may still write there; a stale profile in the temp folder is harmless.
      }
    });
    chrome.kill();
  });
