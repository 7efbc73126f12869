// A Web Worker of the basins page: an instance of the same wasm module,
// running the library's CPU engine on the jobs the page posts (postcard
// bytes in, postcard bytes out; a string back on failure).
import init, { worker_run_job } from './pkg/basins_web.js';

let ready = null;

// Set at once, so that no job posted during start-up is lost.
self.onmessage = async (event) => {
  if (ready === null) {
    // The page's first message is its compiled WebAssembly.Module, shared
    // rather than fetched and compiled again.
    if (event.data instanceof WebAssembly.Module) {
      ready = init({ module_or_path: event.data });
      return;
    }
    ready = init();
  }
  try {
    await ready;
    // A task's progress goes back as a number, its answer as bytes.
    const result = worker_run_job(new Uint8Array(event.data), (done) => self.postMessage(done));
    self.postMessage(result, [result.buffer]);
  } catch (e) {
    self.postMessage(String(e && e.stack ? e.stack : e));
  }
};
