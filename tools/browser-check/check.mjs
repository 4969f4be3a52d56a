// Opens trussclimb report pages in headless Chromium (Playwright drives it) and checks what a
// person would see. Usage: node check.mjs DIR, where DIR holds (tools/browser-check.sh makes
// them): pass.html + pass-replay.json (`replay --json` of its recording), fail.html +
// fail-verdict.json (`verify --json` of a run with contacts), cut.html (a cut recording's page).
import { readFileSync } from "node:fs";
import { join } from "node:path";
import { chromium } from "playwright-core";
import { decodePng } from "./png.mjs";

const dir = process.argv[2];
const MAX_PLOT_POINTS = 2000; // docs/report.md: every k-th message, k = ceil(n / 2000)
const results = [];
function check(name, ok, detail) {
  results.push(ok);
  console.log(`${ok ? "ok  " : "FAIL"} ${name}${detail ? ": " + detail : ""}`);
}

const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM || "/usr/bin/chromium",
  args: ["--no-sandbox", "--use-gl=swiftshader", "--enable-unsafe-swiftshader", "--disable-gpu-sandbox",
    "--disable-background-networking", "--disable-component-update", "--disable-sync", "--no-first-run"],
});

async function open(file) {
  const page = await browser.newPage({ viewport: { width: 1280, height: 900 }, deviceScaleFactor: 1 });
  const errors = [];
  page.on("pageerror", (e) => errors.push("page error: " + e.message));
  page.on("console", (m) => { if (m.type() === "error") errors.push("console error: " + m.text()); });
  // Offline: any request that leaves the file is refused and counted.
  const requests = [];
  await page.route("**/*", (route) => {
    const url = route.request().url();
    if (url.startsWith("file:") || url.startsWith("blob:") || url.startsWith("data:")) return route.continue();
    requests.push(url);
    return route.abort();
  });
  await page.goto("file://" + join(dir, file));
  await page.waitForFunction(() => window.trussclimbReport && window.trussclimbReport.ready, null, { timeout: 20000 });
  return { page, errors, requests };
}

async function canvasShot(page) {
  const box = await page.locator("#canvas").boundingBox();
  const png = await page.screenshot({ clip: box });
  return { box, img: decodePng(png) };
}

function variance(img) {
  let n = 0, sum = 0, sum2 = 0;
  for (let i = 0; i < img.width * img.height; i++) {
    const v = (img.rgba[4 * i] + img.rgba[4 * i + 1] + img.rgba[4 * i + 2]) / 3;
    n++; sum += v; sum2 += v * v;
  }
  return sum2 / n - (sum / n) ** 2;
}

// Fraction of pixels inside `r` (page px, relative to the shot's `box`) that differ.
function differing(a, b, box, r) {
  const x0 = Math.max(0, Math.floor(r.x0 - box.x)), x1 = Math.min(a.width, Math.ceil(r.x1 - box.x));
  const y0 = Math.max(0, Math.floor(r.y0 - box.y)), y1 = Math.min(a.height, Math.ceil(r.y1 - box.y));
  let n = 0, d = 0;
  for (let y = y0; y < y1; y++) for (let x = x0; x < x1; x++) {
    const i = 4 * (y * a.width + x);
    n++;
    if (Math.abs(a.rgba[i] - b.rgba[i]) + Math.abs(a.rgba[i + 1] - b.rgba[i + 1]) + Math.abs(a.rgba[i + 2] - b.rgba[i + 2]) > 30) d++;
  }
  return { n, frac: n ? d / n : 0 };
}

function union(a, b) {
  return { x0: Math.min(a.x0, b.x0), y0: Math.min(a.y0, b.y0), x1: Math.max(a.x1, b.x1), y1: Math.max(a.y1, b.y1) };
}

function clean(name, o) {
  check(`${name}: no script errors`, o.errors.length === 0, o.errors.join("; "));
  check(`${name}: no network requests`, o.requests.length === 0, o.requests.join(", "));
}

// ---- a passing run ----------------------------------------------------------------------
{
  const o = await open("pass.html");
  const { page } = o;
  clean("pass page", o);
  check("pass page: verdict shown", (await page.locator("#verdict").textContent()) === "PASS");
  const start = await canvasShot(page);
  const v = variance(start.img);
  check("pass page: the 3D canvas is not blank", v > 50, `pixel variance ${v.toFixed(1)}`);
  // Drive the slider as a person does: focus it, Home, then End.
  const slider = page.locator("#slider");
  await slider.focus();
  await page.keyboard.press("Home");
  const boxA = await page.evaluate(() => window.trussclimbReport.robotScreenBox());
  const a = await canvasShot(page);
  await page.keyboard.press("End");
  const tEnd = await page.evaluate(() => window.trussclimbReport.time());
  const boxB = await page.evaluate(() => window.trussclimbReport.robotScreenBox());
  const b = await canvasShot(page);
  const region = union(boxA, boxB);
  const diff = differing(a.img, b.img, a.box, region);
  check("pass page: the slider moves the robot", tEnd > 1 && diff.frac > 0.02,
    `t ${tEnd.toFixed(3)} s, ${(100 * diff.frac).toFixed(1)}% of ${diff.n} px in the robot's region differ`);
  // Plots: the recorded messages, every k-th.
  const replay = JSON.parse(readFileSync(join(dir, "pass-replay.json"), "utf8"));
  const recorded = (t) => replay.topics.find((x) => x.topic === t).message_count;
  const expect = (n) => Math.ceil(n / Math.max(1, Math.ceil(n / MAX_PLOT_POINTS)));
  const counts = await page.evaluate(() => window.trussclimbReport.pointCounts());
  const dom = await page.evaluate(() => Object.fromEntries([...document.querySelectorAll(".plot")].map((d) => [d.id, Number(d.dataset.points)])));
  for (const [id, topic] of [["plot-clearance", "/tf"], ["plot-joints", "/joint_states"], ["plot-tracking", "/tracking_error"]]) {
    const want = expect(recorded(topic));
    check(`pass page: ${id} has the recorded number of points`, counts[id] === want && dom[id] === want,
      `${counts[id]} plotted, ${dom[id]} in the DOM, ${want} expected from ${recorded(topic)} ${topic} messages`);
  }
  await page.close();
}

// ---- a failing run: its contacts ------------------------------------------------------------
{
  const o = await open("fail.html");
  const { page } = o;
  clean("fail page", o);
  check("fail page: verdict shown", (await page.locator("#verdict").textContent()) === "FAIL");
  const verdict = JSON.parse(readFileSync(join(dir, "fail-verdict.json"), "utf8"));
  const want = verdict.steps.flatMap((s) => s.contacts);
  check("fail page: the run has contacts", want.length > 0, `${want.length} in the verdict`);
  const runs = await page.evaluate(() => window.trussclimbReport.data.contacts);
  const tl = await page.locator("#timeline").boundingBox();
  const tMax = await page.evaluate(() => Number(document.getElementById("slider").max));
  for (const c of want) {
    const other = "pole" in c.other ? "pole " + c.other.pole : "link " + c.other.link;
    const name = `contact ${c.link} with ${other}`;
    const first = runs.findIndex((r) => r.link === c.link && r.other === other);
    check(`fail page: ${name}: timeline entry at its time`, first >= 0 && Math.abs(runs[first].t0 - c.first_time) < 2e-3,
      first >= 0 ? `${runs[first].t0} s on the page, ${c.first_time.toFixed(4)} s in the verdict` : "no entry");
    if (first < 0) continue;
    const entry = page.locator(`.tl-entry[data-index="${first}"]`);
    const eb = await entry.boundingBox();
    const xFrac = (eb.x - tl.x) / tl.width;
    check(`fail page: ${name}: entry drawn at its time on the timeline`, Math.abs(xFrac - c.first_time / tMax) < 0.01,
      `at ${(100 * xFrac).toFixed(2)}% of the timeline, ${(100 * c.first_time / tMax).toFixed(2)}% expected`);
    // Click just inside its left end: the replay jumps to the contact.
    await entry.click({ position: { x: 1, y: eb.height / 2 } });
    const t = await page.evaluate(() => window.trussclimbReport.time());
    check(`fail page: ${name}: clicking it jumps the replay there`, Math.abs(t - c.first_time) < 2e-3, `replay at ${t} s`);
    // The marker of the run holding the deepest point sits at the verdict's point.
    const deepest = runs.findIndex((r) => r.link === c.link && r.other === other &&
      Math.hypot(...r.point.map((v, k) => v - c.point[k])) < 1e-3);
    check(`fail page: ${name}: a marker at the contact's position`, deepest >= 0,
      `verdict point ${c.point.map((v) => v.toFixed(4))}`);
    if (deepest < 0) continue;
    await page.evaluate((t0) => window.trussclimbReport.setTime(t0), runs[deepest].t0);
    const world = await page.evaluate((i) => window.trussclimbReport.markerWorld(i), deepest);
    const at = await page.evaluate((i) => window.trussclimbReport.markerScreen(i), deepest);
    const shot = await canvasShot(page);
    let red = 0;
    for (let dy = -2; dy <= 2; dy++) for (let dx = -2; dx <= 2; dx++) {
      const x = Math.round(at.x - shot.box.x) + dx, y = Math.round(at.y - shot.box.y) + dy;
      if (x < 0 || y < 0 || x >= shot.img.width || y >= shot.img.height) continue;
      const i = 4 * (y * shot.img.width + x), [r, g, bl] = shot.img.rgba.subarray(i, i + 3);
      if (r > 180 && g < 100 && bl < 100) red++;
    }
    const placed = Math.hypot(...world.map((v, k) => v - c.point[k])) < 1e-3;
    check(`fail page: ${name}: the marker is drawn red where the contact is`, placed && at.visible && at.inView && red >= 5,
      `marker at (${world.map((v) => v.toFixed(4))}), ${red} of 25 px red around (${at.x.toFixed(0)}, ${at.y.toFixed(0)})`);
  }
  await page.close();
}

// ---- a cut recording ----------------------------------------------------------------------
{
  const o = await open("cut.html");
  const { page } = o;
  clean("cut page", o);
  const banner = page.locator("#incomplete");
  const text = (await banner.count()) ? await banner.textContent() : "";
  check("cut page: says it is incomplete", /Incomplete recording/.test(text), text);
  const shot = await canvasShot(page);
  check("cut page: the 3D canvas is not blank", variance(shot.img) > 50, `pixel variance ${variance(shot.img).toFixed(1)}`);
  await page.close();
}

await browser.close();
const failed = results.filter((r) => !r).length;
console.log(`browser-check: ${results.length - failed} passed, ${failed} failed`);
process.exit(failed ? 1 : 0);
