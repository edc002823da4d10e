// The console page's build (docs/CONSOLE.md): relative asset paths, so the files work from any
// folder `rehab serve` is given; CMake passes --outDir (build/share/rehab/web).
import { defineConfig } from "vite";

export default defineConfig({
  base: "./",
  build: { target: "es2022", chunkSizeWarningLimit: 1000, sourcemap: false },
});
