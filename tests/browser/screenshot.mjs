// Load a Rerun web-viewer URL in headless Debian Chromium, wait until the viewer has drawn
// the recording, save a screenshot and print a JSON report (console errors, crash signs).
// Usage: node screenshot.mjs URL OUT.png [TIMEOUT_S]
import { chromium } from "playwright-core";
import { mkdtempSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";

const [url, out, timeoutText] = process.argv.slice(2);
const timeout = 1000 * Number(timeoutText || 90);
const executablePath = process.env.CHROMIUM || "/usr/bin/chromium";
const profile = mkdtempSync(join(tmpdir(), "tflsim-chromium-"));
const context = await chromium.launchPersistentContext(profile, {
  executablePath,
  headless: true,
  viewport: { width: 1400, height: 800 },
  args: [
    "--no-sandbox", "--disable-quic", "--no-first-run", "--disable-background-networking",
    "--disable-component-update", "--disable-sync", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
  ],
});
const page = context.pages()[0] || (await context.newPage());
const messages = [];
page.on("console", (m) => messages.push({ type: m.type(), text: m.text() }));
page.on("pageerror", (e) => messages.push({ type: "pageerror", text: String(e) }));
const started = Date.now();
await page.goto(url, { waitUntil: "load", timeout });
// The viewer is a WebAssembly app drawing into a canvas: wait for the canvas, then until its
// pixels stop being a blank loading screen (many distinct colours once views are drawn).
await page.waitForSelector("canvas", { timeout });
let colours = 0;
while (Date.now() - started < timeout) {
  await page.waitForTimeout(2000);
  const shot = await page.screenshot();
  colours = await page.evaluate(async (b64) => {
    const image = new Image();
    image.src = "data:image/png;base64," + b64;
    await image.decode();
    const canvas = new OffscreenCanvas(image.width, image.height);
    const g = canvas.getContext("2d");
    g.drawImage(image, 0, 0);
    const data = g.getImageData(0, 0, image.width, image.height).data;
    const seen = new Set();
    for (let i = 0; i < data.length; i += 4 * 7) seen.add((data[i] << 16) | (data[i + 1] << 8) | data[i + 2]);
    return seen.size;
  }, shot.toString("base64"));
  if (colours > 200) break;
}
await page.waitForTimeout(3000); // let the plots settle
await page.screenshot({ path: out });
const crashed = messages.some((m) => /panic|crash|RuntimeError: unreachable/i.test(m.text));
console.log(JSON.stringify({ colours, crashed, seconds: (Date.now() - started) / 1000, messages: messages.slice(-40) }));
await context.close();
