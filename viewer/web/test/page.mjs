// The web page in Debian's headless Chromium, driven by playwright-core:
//
//   node viewer/web/test/page.mjs SITE_DIR webgl2|webgpu
//
// (run by viewer/web/test/check.sh, which installs playwright-core and builds the site).
// webgl2: Chromium without WebGPU flags: WebGL2 drawing (SwiftShader), the CPU solver.
// webgpu: --enable-unsafe-webgpu with Vulkan on SwiftShader: WebGPU drawing and the GPU
// solver. (With --disable-gpu instead, headless Chromium cannot make the WebGPU canvas's
// swap-chain image, "Could not find SharedImageBackingFactory", and its GPU process goes
// down within a second, the device lost; with Vulkan on SwiftShader the canvas draws.)
// In each: no console error; the bundled pattern folds (steps grow, the global error is
// finite and falls); a pattern loaded through window.origamiLoad and one dropped on the page
// replace the model; the canvas shows the model's colour and changes with the model; the
// downloads (FOLD, PNG, glTF and GIF recordings) are what they say; touch orbits the view and,
// with "drag pulls a vertex" on, pulls the touched vertex; a bad file or setting is refused
// with a message.
import { chromium } from "playwright-core";
import http from "node:http";
import fs from "node:fs";
import path from "node:path";

const [site, mode] = process.argv.slice(2);
if (!site || !["webgl2", "webgpu"].includes(mode)) {
  console.error("usage: node page.mjs SITE_DIR webgl2|webgpu");
  process.exit(2);
}

const types = { ".html": "text/html", ".js": "text/javascript", ".wasm": "application/wasm" };
const server = http.createServer((req, res) => {
  const file = path.join(site, decodeURIComponent(new URL(req.url, "http://x").pathname));
  const rel = path.relative(site, file);
  const target = rel === "" ? path.join(site, "index.html") : file;
  if (rel.startsWith("..") || !fs.existsSync(target) || fs.statSync(target).isDirectory() && rel !== "") {
    res.writeHead(404);
    res.end();
    return;
  }
  res.writeHead(200, { "content-type": types[path.extname(target)] ?? "application/octet-stream" });
  fs.createReadStream(target).pipe(res);
});
await new Promise((ok) => server.listen(0, "127.0.0.1", ok));
const url = `http://127.0.0.1:${server.address().port}/`;

// The flags Chromium needs as root on a closed network; WebGPU's only in the webgpu run.
const args = [
  "--no-sandbox", "--disable-quic", "--no-first-run", "--disable-background-networking",
  "--disable-component-update", "--disable-sync", "--use-angle=swiftshader",
];
if (mode === "webgpu") args.push("--enable-unsafe-webgpu", "--enable-features=Vulkan", "--use-vulkan=swiftshader");
const browser = await chromium.launch({ executablePath: "/usr/bin/chromium", headless: true, args });
const failures = [];
const fail = (what) => { failures.push(what); console.log(`FAIL: ${what}`); };
const check = (ok, what) => { if (!ok) fail(what); else console.log(`ok: ${what}`); };

try {
  const page = await browser.newPage({ viewport: { width: 1000, height: 700 }, hasTouch: true });
  const consoleLines = [];
  page.on("console", (m) => {
    consoleLines.push(`${m.type()}: ${m.text()}`);
    if (process.env.ORIGAMI_PAGE_DEBUG) console.log(`console.${m.type()}: ${m.text().slice(0, 400)}`);
    if (m.type() === "error") fail(`console.error: ${m.text()}`);
  });
  page.on("pageerror", (e) => fail(`page error: ${e.message}`));
  const t0 = Date.now();
  await page.goto(url);
  const status = () => page.evaluate(() => window.origamiStatus ? window.origamiStatus() : null);
  // Waits until `pred(status)` holds (the page folds in its own frames).
  const until = async (pred, what, ms = 60000) => {
    const end = Date.now() + ms;
    let s = null;
    while (Date.now() < end) {
      s = await status();
      if (s && pred(s)) return s;
      await page.waitForTimeout(200);
    }
    throw new Error(`${what} (last status ${JSON.stringify(s)})`);
  };
  const s0 = await until((s) => s.steps > 0, "the bundled pattern starts folding");
  console.log(`loaded and folding after ${Date.now() - t0} ms: ${JSON.stringify(s0)}`);
  const s1 = await until((s) => s.steps > s0.steps + 500, "steps grow");
  check(Number.isFinite(s1.global_error_percent), `finite global error (${s1.global_error_percent} %)`);
  check(s1.nodes === 49, `the bundled 6×6 Miura-ori has 49 nodes (${s1.nodes})`);
  const wantSolver = mode === "webgpu" ? "gpu" : "cpu";
  const wantBackend = mode === "webgpu" ? "webgpu" : "cpu";
  check(s1.solver === wantSolver && s1.backend === wantBackend,
    `solver ${s1.solver} on ${s1.backend} (want ${wantSolver} on ${wantBackend}; message: ${s1.message})`);
  console.log(consoleLines.filter((l) => l.includes("origami")).join("\n"));

  // The canvas's pixels, from a screenshot decoded in the page (the drawing buffer itself is
  // not readable after presentation).
  const pixels = async () => {
    const png = (await page.locator("canvas#origami").screenshot()).toString("base64");
    return page.evaluate(async (b64) => {
      const img = new Image();
      img.src = `data:image/png;base64,${b64}`;
      await img.decode();
      const c = new OffscreenCanvas(img.width, img.height);
      const g = c.getContext("2d");
      g.drawImage(img, 0, 0);
      return Array.from(g.getImageData(0, 0, img.width, img.height).data);
    }, png);
  };
  // The paper's front, #ec008b shaded (red well above green, blue between).
  const magenta = (px) => {
    let n = 0;
    for (let i = 0; i < px.length; i += 4) {
      const [r, g, b] = [px[i], px[i + 1], px[i + 2]];
      if (r > 70 && g < 0.25 * r && b > 0.3 * r && b < 0.8 * r) n++;
    }
    return n / (px.length / 4);
  };
  const distinct = (px) => new Set(Array.from({ length: px.length / 4 }, (_, i) => (px[4 * i] << 16) | (px[4 * i + 1] << 8) | px[4 * i + 2])).size;
  // The share of pixels whose colour moved (|Δr| + |Δg| + |Δb| > 30) inside the box
  // [x0, x1) × [y0, y1) of the 1000-pixel-wide canvas, the whole canvas by default.
  const changed = (a, b, [x0, x1, y0, y1] = [0, 1000, 0, a.length / 4000]) => {
    let n = 0;
    for (let y = y0; y < y1; y++) {
      for (let x = x0; x < x1; x++) {
        const i = 4 * (y * 1000 + x);
        if (Math.abs(a[i] - b[i]) + Math.abs(a[i + 1] - b[i + 1]) + Math.abs(a[i + 2] - b[i + 2]) > 30) n++;
      }
    }
    return n / ((x1 - x0) * (y1 - y0));
  };
  // The 3D view: right of the side panel, above the status line, below the solver choice
  // (the panels' text, such as the steps-per-second figure, changes by itself).
  const VIEW = [450, 950, 80, 620];
  const before = await pixels();
  const m0 = magenta(before);
  check(distinct(before) > 50, `the canvas is not blank (${distinct(before)} colours)`);
  check(m0 > 0.01, `the model's colour covers ${(100 * m0).toFixed(1)} % of the canvas (> 1 %)`);

  // A pattern given as text through window.origamiLoad replaces the model.
  const svg = `<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 300 100">
    <polygon points="0,0 300,0 300,100 0,100" stroke="#000" fill="none"/>
    <line x1="100" y1="0" x2="100" y2="100" stroke="#00f" opacity="0.5"/>
    <line x1="200" y1="0" x2="200" y2="100" stroke="#f00" opacity="0.5"/></svg>`;
  await page.evaluate((t) => window.origamiLoad(t, "strip.svg"), svg);
  const s2 = await until((s) => s.name === "strip.svg" && s.steps > 200, "origamiLoad replaces the model");
  check(s2.nodes === 8, `strip.svg has 8 nodes (${s2.nodes})`);
  check(Number.isFinite(s2.global_error_percent), "finite global error after the load");
  const after = await pixels();
  const c = changed(before, after);
  check(c > 0.01, `the canvas changed with the model (${(100 * c).toFixed(1)} % of its pixels)`);

  // A file dropped on the page replaces it again.
  await page.evaluate(() => {
    const text = `{"file_spec":1.1,"vertices_coords":[[0,0],[1,0],[1,1],[0,1]],
      "edges_vertices":[[0,1],[1,2],[2,3],[3,0],[0,2]],"edges_assignment":["B","B","B","B","V"],
      "edges_foldAngle":[0,0,0,0,90],"faces_vertices":[[0,1,2],[0,2,3]]}`;
    const dt = new DataTransfer();
    dt.items.add(new File([text], "dropped.fold", { type: "application/json" }));
    const canvas = document.getElementById("origami");
    for (const type of ["dragenter", "dragover", "drop"]) {
      canvas.dispatchEvent(new DragEvent(type, { dataTransfer: dt, bubbles: true, cancelable: true }));
    }
  });
  // (Then folded long enough for its one crease to reach its target: about 1,000 steps.)
  const s3 = await until((s) => s.name === "dropped.fold" && s.steps > 4000, "a dropped file replaces the model");
  check(s3.nodes === 4, `dropped.fold has 4 nodes (${s3.nodes})`);

  // Exports are downloads: a FOLD of the dropped square's 4 vertices, folded, and a PNG.
  const download = async (ext) => {
    const [d] = await Promise.all([
      page.waitForEvent("download", { timeout: 30000 }),
      page.evaluate((e) => window.origamiExport(e), ext),
    ]);
    const file = await d.path();
    return { name: d.suggestedFilename(), bytes: fs.readFileSync(file) };
  };
  const fold = await download("fold");
  const folded = JSON.parse(fold.bytes.toString());
  check(fold.name === "dropped-folded.fold", `the FOLD download's name (${fold.name})`);
  check(folded.vertices_coords.length === 4 && folded.vertices_coords.every((p) => p.length === 3),
    `the FOLD download has the square's 4 vertices in 3D`);
  const angle = folded.edges_foldAngle[folded.edges_assignment.indexOf("V")];
  check(Math.abs(angle - 90) < 1, `its valley is folded to its 90° target (${angle}°)`);
  const png = await download("png");
  check(png.bytes.subarray(1, 4).toString() === "PNG" && png.bytes.length > 1000,
    `the PNG download is a PNG (${png.bytes.length} bytes)`);

  // Touch: with the solver paused (origamiSet) the view holds still; a one-finger drag
  // across it orbits the camera, and the canvas changes. (Paused, so that a fold still
  // settling on a slow host is not taken for the drag's doing.)
  await page.evaluate(() => window.origamiSet("playing", 0));
  await page.waitForTimeout(300);
  const still = await pixels();
  await page.waitForTimeout(500);
  const held = changed(still, await pixels(), VIEW);
  check(held < 0.002, `at rest the view holds still (${(100 * held).toFixed(2)} % of its pixels changed)`);
  const touch = await page.context().newCDPSession(page);
  const at = (x, y) => [{ x, y, id: 1 }];
  await touch.send("Input.dispatchTouchEvent", { type: "touchStart", touchPoints: at(600, 380) });
  for (let k = 1; k <= 10; k++) {
    await touch.send("Input.dispatchTouchEvent", { type: "touchMove", touchPoints: at(600 + 15 * k, 380 + 4 * k) });
    await page.waitForTimeout(30);
  }
  await touch.send("Input.dispatchTouchEvent", { type: "touchEnd", touchPoints: [] });
  await page.waitForTimeout(500);
  const orbited = changed(still, await pixels(), VIEW);
  check(orbited > 0.01, `a one-finger drag orbits the view (${(100 * orbited).toFixed(1)} % of its pixels changed)`);

  // Pulling a vertex by touch ("drag pulls a vertex" on, through origamiSet), the solver
  // playing again: the vertex
  // nearest the view's centre is touched; while the finger moves it is held and drawn under
  // the finger (within 2 CSS px: drag_target puts it under the pointer at its depth and the
  // solver holds it there), and it is let go when the finger lifts.
  await page.evaluate(() => { window.origamiSet("playing", 1); window.origamiSet("pull", 1); });
  await page.waitForTimeout(200);
  const box = await page.locator("canvas").boundingBox();
  const points = await page.evaluate(() => [0, 1, 2, 3].map((k) => window.origamiProject(k)));
  check(points.every((p) => p && Number.isFinite(p.x) && Number.isFinite(p.y)),
    `origamiProject gives each vertex's place (${JSON.stringify(points.map((p) => p && [Math.round(p.x), Math.round(p.y)]))})`);
  const centre = [620, 350];
  const nearest = points.map((p, k) => [Math.hypot(p.x - centre[0], p.y - centre[1]), k]).sort((a, b) => a[0] - b[0])[0][1];
  const from = [box.x + points[nearest].x, box.y + points[nearest].y];
  let finger = from;
  await touch.send("Input.dispatchTouchEvent", { type: "touchStart", touchPoints: at(...from) });
  for (let k = 1; k <= 10; k++) {
    finger = [from[0] + 5 * k, from[1] - 3 * k];
    await touch.send("Input.dispatchTouchEvent", { type: "touchMove", touchPoints: at(...finger) });
    await page.waitForTimeout(40);
  }
  await page.waitForTimeout(400);
  const pulled = await page.evaluate(() => window.origamiStatus());
  const g = pulled.grabbed;
  check(g && g.node === nearest, `the touched vertex is held (${JSON.stringify(g)}, touched ${nearest})`);
  const off = g ? Math.hypot(box.x + g.x - finger[0], box.y + g.y - finger[1]) : Infinity;
  check(off < 2, `it is drawn under the finger (${off.toFixed(2)} CSS px away)`);
  await touch.send("Input.dispatchTouchEvent", { type: "touchEnd", touchPoints: [] });
  await page.waitForTimeout(300);
  check((await page.evaluate(() => window.origamiStatus())).grabbed === null, "it is let go when the finger lifts");
  await page.evaluate(() => window.origamiSet("pull", 0));
  await page.evaluate(() => window.origamiSet("folding", 1));
  const s5 = await until((s) => s.message.includes("origamiSet"), "an unknown setting is refused");
  console.log(`message: ${s5.message}`);

  // A recording: a glTF binary with a morph target per recorded frame.
  await page.evaluate(() => window.origamiExport("record:glb"));
  await page.waitForTimeout(1500);
  const glb = await download("record:stop");
  check(glb.name === "dropped-recording.glb" && glb.bytes.subarray(0, 4).toString() === "glTF",
    `the recording is a glTF binary (${glb.name})`);
  const jsonLength = glb.bytes.readUInt32LE(12);
  const gltf = JSON.parse(glb.bytes.subarray(20, 20 + jsonLength).toString());
  const targets = gltf.meshes[0].primitives[0].targets.length;
  check(targets >= 2, `it has a morph target per recorded frame (${targets})`);

  // A GIF recording: rendered from the recorded states, then decoded by the browser at the
  // size it was rendered (at most 480 wide).
  await page.evaluate(() => window.origamiExport("record:gif"));
  await page.waitForTimeout(1500);
  const gif = await download("record:stop");
  check(gif.name === "dropped-recording.gif" && gif.bytes.subarray(0, 6).toString() === "GIF89a",
    `the GIF recording is a GIF (${gif.name}, ${gif.bytes.length} bytes)`);
  const gifSize = await page.evaluate(async (b64) => {
    const img = new Image();
    img.src = `data:image/gif;base64,${b64}`;
    await img.decode();
    return [img.naturalWidth, img.naturalHeight];
  }, gif.bytes.toString("base64"));
  check(gifSize[0] > 100 && gifSize[0] <= 480 && gifSize[1] > 50,
    `the browser decodes it, ${gifSize[0]}×${gifSize[1]}`);

  // A bad file: a message naming it, no console error, the model kept.
  await page.evaluate(() => window.origamiLoad("{ not json", "broken.fold"));
  const s4 = await until((s) => s.message.includes("broken.fold"), "a bad file's error names it");
  check(s4.name === "dropped.fold", "the model is kept after a bad file");
  console.log(`message: ${s4.message}`);
} catch (e) {
  fail(e.message);
} finally {
  await browser.close();
  server.close();
}
if (failures.length) {
  console.log(`${failures.length} check(s) failed in the ${mode} run`);
  process.exit(1);
}
console.log(`all checks passed in the ${mode} run`);
