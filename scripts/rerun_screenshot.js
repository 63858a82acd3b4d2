const { chromium } = require('playwright-core');
(async () => {
  const url = process.argv[2], out = process.argv[3], wait = parseInt(process.argv[4] || '20000');
  const browser = await chromium.launch({ executablePath: '/usr/bin/chromium',
    args: ['--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--ignore-gpu-blocklist', '--enable-unsafe-webgpu'] });
  const page = await browser.newPage({ viewport: { width: 1600, height: 1000 } });
  page.on('console', m => { if (m.type() === 'error') console.log('console:', m.text().slice(0, 200)); });
  await page.goto(url);
  await page.waitForTimeout(wait);
  await page.screenshot({ path: out });
  await browser.close();
})();
