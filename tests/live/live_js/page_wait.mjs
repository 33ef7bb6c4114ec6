// Waits shared by the live-page browser checks (page_check.mjs, sim_check.mjs).

// The page updates its readouts when it draws; a loaded machine (software rendering on two
// shared cores) can take longer than a frame's worth. Waits up to `timeoutMs` for the right
// leader joints the page shows to differ from `q0` (its comma-separated readout) by more than
// `eps` rad in some joint; returns either way (the caller asserts by how much they moved).
export async function waitForJointChange(page, q0, eps, timeoutMs = 20000) {
  await page
    .waitForFunction(
      ([first, tol]) => {
        const a = (document.body.dataset.leaderQRight ?? "").split(",").map(Number);
        const b = first.split(",").map(Number);
        return a.length === b.length && a.some((v, i) => Math.abs(v - b[i]) > tol);
      },
      [q0, eps],
      { timeout: timeoutMs },
    )
    .catch(() => {});
}
