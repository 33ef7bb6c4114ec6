// The page is served by the OpenMaster live server from the build directory; relative asset
// paths so it works at any mount point, no network at run time.
import { defineConfig } from "vite";

export default defineConfig({
  base: "./",
  build: { outDir: "dist", emptyOutDir: true, chunkSizeWarningLimit: 2000 },
});
