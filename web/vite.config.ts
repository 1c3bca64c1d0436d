// Vite build of the dashboard. `base: './'` makes every asset URL relative, so the same dist/ works
// when uwbd serves it at `/` or under a prefix. `vite dev` proxies the API to a running uwbd:
// UWB_HTTP (default http://127.0.0.1:8080) for /v1 (REST and the WebSocket) and /healthz.
import { defineConfig } from 'vitest/config';

const target = process.env.UWB_HTTP ?? 'http://127.0.0.1:8080';

export default defineConfig({
  base: './',
  build: {
    outDir: 'dist',
    emptyOutDir: true,
    sourcemap: true,
    chunkSizeWarningLimit: 600,
  },
  server: {
    host: '127.0.0.1',
    proxy: {
      '/v1': { target, ws: true, changeOrigin: true },
      '/healthz': { target, changeOrigin: true },
    },
  },
  test: {
    environment: 'node',
    include: ['src/**/*.test.ts'],
  },
});
