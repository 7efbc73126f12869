//! The browser explorer in headless Chromium, driven over W3C WebDriver:
//! the page's CPU map (Web Workers, wasm) against `basins map` on the native
//! CPU engine, bitwise; the `#scene=` link contract; a refused link; a
//! screenshot that shows a map.
//!
//! Needs `scripts/web.sh build` (web/dist), `chromium` and `chromedriver`;
//! each test fails, naming what is missing, when one is not there (CI
//! installs them: .ci/run).

use std::io::{BufRead, BufReader, Write};
use std::net::{TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use base64::Engine as _;
use basins::scene::Scene;
use serde_json::{Value, json};

/// One browser at a time: the maps share two cores.
static BROWSER: Mutex<()> = Mutex::new(());

/// Longest wait for a map in the page (the 32 x 32 Fig. 2 map takes well
/// under a minute on two cores; lavapipe-era CI machines are slower).
const MAP_PATIENCE: Duration = Duration::from_secs(600);

fn dist() -> PathBuf {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("web/dist");
    assert!(
        dir.join("pkg/basins_web_bg.wasm").is_file(),
        "{} has no built page: run `scripts/web.sh build` first",
        dir.display()
    );
    dir
}

fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// A static file server for web/dist on 127.0.0.1 (a thread per request).
fn serve(dir: PathBuf) -> u16 {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let port = listener.local_addr().unwrap().port();
    std::thread::spawn(move || {
        for stream in listener.incoming().flatten() {
            let dir = dir.clone();
            std::thread::spawn(move || {
                let _ = answer(stream, &dir);
            });
        }
    });
    port
}

fn answer(mut stream: TcpStream, dir: &Path) -> std::io::Result<()> {
    let mut line = String::new();
    let mut reader = BufReader::new(stream.try_clone()?);
    reader.read_line(&mut line)?;
    // The rest of the request's head.
    loop {
        let mut h = String::new();
        if reader.read_line(&mut h)? <= 2 {
            break;
        }
    }
    let path = line.split_whitespace().nth(1).unwrap_or("/");
    let path = path.split(['?', '#']).next().unwrap_or("/");
    let rel = if path == "/" {
        "index.html"
    } else {
        &path[1..]
    };
    let file = dir.join(rel);
    let (status, body, mime) = match std::fs::read(&file) {
        Ok(body) if !rel.contains("..") => {
            let mime = match file.extension().and_then(|e| e.to_str()) {
                Some("html") => "text/html; charset=utf-8",
                Some("js") => "text/javascript",
                Some("wasm") => "application/wasm",
                _ => "application/octet-stream",
            };
            ("200 OK", body, mime)
        }
        _ => ("404 Not Found", b"not found".to_vec(), "text/plain"),
    };
    write!(
        stream,
        "HTTP/1.1 {status}\r\nContent-Type: {mime}\r\nContent-Length: {}\r\nConnection: close\r\n\r\n",
        body.len()
    )?;
    stream.write_all(&body)
}

fn find_program(names: &[&str]) -> PathBuf {
    for name in names {
        if let Ok(out) = Command::new("which").arg(name).output()
            && out.status.success()
        {
            return PathBuf::from(String::from_utf8_lossy(&out.stdout).trim());
        }
    }
    panic!(
        "none of {names:?} is on PATH: the browser tests need Debian's chromium and \
         chromium-driver (apt-get install chromium chromium-driver)"
    );
}

/// A headless Chromium under chromedriver, one WebDriver session.
struct Browser {
    driver: Child,
    base: String,
    session: String,
}

impl Browser {
    fn start() -> Browser {
        Browser::start_with(&[])
    }

    /// Chromium with `extra` arguments on top of the headless ones.
    fn start_with(extra: &[&str]) -> Browser {
        let chromium = find_program(&["chromium", "chromium-browser"]);
        let chromedriver = find_program(&["chromedriver"]);
        let port = free_port();
        let driver = Command::new(chromedriver)
            .arg(format!("--port={port}"))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("starting chromedriver");
        let base = format!("http://127.0.0.1:{port}");
        let deadline = Instant::now() + Duration::from_secs(30);
        while ureq::get(&format!("{base}/status")).call().is_err() {
            assert!(Instant::now() < deadline, "chromedriver did not start");
            std::thread::sleep(Duration::from_millis(100));
        }
        // Without --enable-unsafe-webgpu (only the WebGPU test adds it): headless
        // Chromium's screenshots of a WebGPU canvas (SwiftShader) come out
        // blank, while WebGL ones show the window.
        let mut args = vec![
            "--headless=new",
            "--no-sandbox",
            "--window-size=1280,820",
            "--disable-dev-shm-usage",
        ];
        args.extend_from_slice(extra);
        let caps = json!({"capabilities": {"alwaysMatch": {"goog:chromeOptions": {
            "binary": chromium,
            "args": args,
        }}}});
        let mut browser = Browser {
            driver,
            base,
            session: String::new(),
        };
        let made = browser.post("/session", caps);
        browser.session = made["sessionId"]
            .as_str()
            .unwrap_or_else(|| panic!("no WebDriver session: {made}"))
            .to_string();
        browser
    }

    fn post(&self, path: &str, body: Value) -> Value {
        let url = format!("{}{path}", self.base);
        let reply = match ureq::post(&url).send_json(body) {
            Ok(r) => r,
            Err(ureq::Error::Status(code, r)) => {
                panic!(
                    "WebDriver {path}: {code} {}",
                    r.into_string().unwrap_or_default()
                )
            }
            Err(e) => panic!("WebDriver {path}: {e}"),
        };
        let v: Value = reply.into_json().expect("WebDriver answers JSON");
        v["value"].clone()
    }

    fn get(&self, path: &str) -> Value {
        let url = format!("{}/session/{}{path}", self.base, self.session);
        let v: Value = ureq::get(&url)
            .call()
            .unwrap_or_else(|e| panic!("WebDriver {path}: {e}"))
            .into_json()
            .unwrap();
        v["value"].clone()
    }

    fn open(&self, url: &str) {
        self.post(
            &format!("/session/{}/url", self.session),
            json!({ "url": url }),
        );
    }

    /// Run `script` (a function body) in the page.
    fn eval(&self, script: &str) -> Value {
        self.post(
            &format!("/session/{}/execute/sync", self.session),
            json!({ "script": script, "args": [] }),
        )
    }

    /// Wait for `window.basins` and return its state once `done` holds.
    fn wait_for(&self, patience: Duration, done: impl Fn(&Value) -> bool) -> Value {
        let deadline = Instant::now() + patience;
        loop {
            let state = self.eval("return window.basins ? window.basins.state() : null;");
            if let Some(e) = state.get("error").and_then(Value::as_str) {
                panic!("the page's session failed: {e}");
            }
            if !state.is_null() && done(&state) {
                return state;
            }
            assert!(
                Instant::now() < deadline,
                "the page did not get there within {patience:?}: {state}"
            );
            std::thread::sleep(Duration::from_millis(250));
        }
    }

    fn screenshot(&self) -> image::RgbaImage {
        let b64 = self.get("/screenshot");
        let png = base64::engine::general_purpose::STANDARD
            .decode(b64.as_str().expect("a screenshot"))
            .unwrap();
        image::load_from_memory(&png).unwrap().to_rgba8()
    }
}

impl Drop for Browser {
    fn drop(&mut self) {
        if !self.session.is_empty() {
            let _ = ureq::delete(&format!("{}/session/{}", self.base, self.session)).call();
        }
        let _ = self.driver.kill();
        let _ = self.driver.wait();
    }
}

fn encode(text: &str) -> String {
    // encodeURIComponent's set: letters, digits and -_.!~*'() stay.
    let mut out = String::new();
    for b in text.bytes() {
        match b {
            b'A'..=b'Z'
            | b'a'..=b'z'
            | b'0'..=b'9'
            | b'-'
            | b'_'
            | b'.'
            | b'!'
            | b'~'
            | b'*'
            | b'\''
            | b'('
            | b')' => out.push(b as char),
            _ => out.push_str(&format!("%{b:02X}")),
        }
    }
    out
}

fn link(port: u16, scene_text: &str) -> String {
    format!("http://127.0.0.1:{port}/#scene={}", encode(scene_text))
}

/// The page on `backend` (`?backend=`), opening `scene_text`.
fn link_on(port: u16, backend: &str, scene_text: &str) -> String {
    format!(
        "http://127.0.0.1:{port}/?backend={backend}#scene={}",
        encode(scene_text)
    )
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("basins-web-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn basins(args: &[&str]) {
    let out = Command::new(env!("CARGO_BIN_EXE_basins"))
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "basins {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// `basins map SCENE --refine boundary --backend cpu --data CSV` (the
/// explorer's refinement), as text.
fn basins_map_csv(scene_text: &str, name: &str) -> String {
    let dir = scratch(name);
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, scene_text).unwrap();
    let csv = dir.join("map.csv");
    basins(&[
        "map",
        scene.to_str().unwrap(),
        "--refine",
        "boundary",
        "--backend",
        "cpu",
        "--data",
        csv.to_str().unwrap(),
        "-o",
        dir.join("map.png").to_str().unwrap(),
    ]);
    let text = std::fs::read_to_string(&csv).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    text
}

/// The CSV without its `# backend` line (the one line that names where
/// the map ran).
fn without_backend(csv: &str) -> Vec<&str> {
    csv.lines()
        .filter(|l| !l.starts_with("# backend:"))
        .collect()
}

/// Run `scene_text` in the page and hold its CSV against `basins map`'s.
fn browser_map_is_native(scene_text: &str, name: &str) -> Browser {
    let port = serve(dist());
    let browser = Browser::start();
    browser.open(&link_on(port, "cpu", scene_text));
    let state = browser.wait_for(MAP_PATIENCE, |s| s["finished"] == true);
    let page_csv = browser.eval("return window.basins.csv();");
    let page_csv = page_csv.as_str().expect("basins.csv() gives text");
    let native = basins_map_csv(scene_text, name);
    let (ours, theirs) = (without_backend(page_csv), without_backend(&native));
    assert_eq!(ours.len(), theirs.len(), "{name}: row counts differ");
    for (k, (a, b)) in ours.iter().zip(&theirs).enumerate() {
        assert_eq!(a, b, "{name}: line {k} differs");
    }
    let total = state["total"].as_f64().unwrap();
    let known = state["computed"].as_f64().unwrap() + state["filled"].as_f64().unwrap();
    assert_eq!(known, total, "{state}");
    let backend = state["backend"].as_str().unwrap();
    assert!(
        backend.starts_with("cpu (f64") && backend.contains("Web Workers"),
        "{state}"
    );
    browser
}

/// The PNG `basins map SCENE --refine boundary --backend cpu -o` writes,
/// made through the library so that its title can name `engine` (the
/// page's), as the page's title does.
fn basins_map_png(scene_text: &str, engine: &str) -> Vec<u8> {
    use basins::model::classify::Catalogue;
    use basins::study::map::{MapRun, compute_map_resumable};
    let scene = Scene::parse(scene_text, Path::new("link.toml")).unwrap();
    let cancel = std::sync::atomic::AtomicBool::new(false);
    let control = basins::engine::Control {
        progress: &|_| {},
        cancel: &cancel,
    };
    let run = MapRun {
        refine: basins::study::refine::Refine::Boundary,
        ..MapRun::default()
    };
    let cpu = basins::backend::cpu_engine(None);
    let catalogue = Catalogue::new(&scene.system);
    let mut map = compute_map_resumable(&scene, &cpu, catalogue, &control, &run).unwrap();
    map.engine = engine.to_string();
    let figure = basins::render::figure::map_figure(
        &map,
        &basins::paint::CpuPainter,
        None,
        basins::model::Precision::F64,
    )
    .unwrap();
    basins::output::png_bytes(&figure).unwrap()
}

fn fig2_text() -> String {
    std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenes/fig2-b1.toml"),
    )
    .unwrap()
}

/// The Fig. 2 scene at `side x side` pixels.
fn fig2_at(side: u32) -> String {
    fig2_text()
        .replace("width = 32", &format!("width = {side}"))
        .replace("height = 32", &format!("height = {side}"))
}

#[test]
fn the_browser_fig2_map_at_32_is_bitwise_basins_maps_and_shows_on_screen() {
    let _one = BROWSER.lock().unwrap_or_else(|e| e.into_inner());
    let text = fig2_text();
    // The shipped scene runs the default protocol, as the page does.
    assert!(!text.contains("preset =") && text.contains("width = 32"));
    let browser = browser_map_is_native(&text, "fig2");
    // basins.png() (the page's download): byte for byte the PNG `basins map`
    // writes for this map, its title naming the page's engine as the CSV's
    // `# backend` line does (the one text that says where a map ran).
    let b64 = browser.eval(
        "const b = window.basins.png(); let s = ''; \
         for (const x of b) s += String.fromCharCode(x); return btoa(s);",
    );
    let png = base64::engine::general_purpose::STANDARD
        .decode(b64.as_str().expect("basins.png() gives bytes"))
        .unwrap();
    let engine = browser.eval("return window.basins.state().backend;");
    let native = basins_map_png(&text, engine.as_str().unwrap());
    if png != native {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("target");
        std::fs::write(dir.join("web-fig2-page.png"), &png).unwrap();
        std::fs::write(dir.join("web-fig2-native.png"), &native).unwrap();
        panic!(
            "the page's PNG ({} bytes) is not basins map's ({} bytes): both in target/web-fig2-*.png",
            png.len(),
            native.len()
        );
    }
    // The page shows a map: many pixels of the central panel in colours of
    // the microstate palette, not a blank canvas.
    // Once a frame has drawn the finished map (the page's own `drawn`),
    // not after a guessed wait.
    browser.wait_for(MAP_PATIENCE, |s| s["drawn"].as_u64().unwrap_or(0) >= 1);
    let shot = browser.screenshot();
    let out = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/web-fig2.png");
    shot.save(&out).unwrap();
    let (w, h) = shot.dimensions();
    let mut colours = std::collections::HashSet::new();
    let mut saturated = 0usize;
    for y in h / 5..4 * h / 5 {
        for x in w / 4..3 * w / 4 {
            let p = shot.get_pixel(x, y).0;
            let (hi, lo) = (p[..3].iter().max().unwrap(), p[..3].iter().min().unwrap());
            if hi - lo > 60 {
                saturated += 1;
                colours.insert([p[0] / 16, p[1] / 16, p[2] / 16]);
            }
        }
    }
    let area = (w / 2 * (3 * h / 5)) as usize;
    assert!(
        saturated > area / 10 && colours.len() >= 4,
        "the screenshot ({}) shows no map: {saturated} coloured pixels of {area}, {} colours",
        out.display(),
        colours.len()
    );
}

#[test]
fn the_browser_map_of_an_n4_scene_is_bitwise_basins_maps() {
    let _one = BROWSER.lock().unwrap_or_else(|e| e.into_inner());
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenes/n4-bi.toml"),
    )
    .unwrap()
    .replace("width = 16", "width = 12")
    .replace("height = 16", "height = 12");
    assert!(text.contains("n = 4") && text.contains("width = 12"));
    browser_map_is_native(&text, "n4");
}

#[test]
fn a_link_restores_its_scene_exactly_and_the_page_makes_the_same_link() {
    let _one = BROWSER.lock().unwrap_or_else(|e| e.into_inner());
    let port = serve(dist());
    let browser = Browser::start();
    // A scene unlike the default in every part the link carries.
    let text = "title = \"a lesson\"\n[system]\nn = 4\nsizes = \"bi\"\n\
                [protocol]\npreset = \"quick\"\nb_tilde = 0.3\n\
                [slice]\nfree = 2\npartners = [[0.21, 0.7], [0.6, 0.35], [0.8, 0.8]]\n\
                window = [0.1, 0.9, 0.05, 0.95]\nwidth = 6\nheight = 5\nnudges = 2\n\
                [view]\ncolor = \"packing\"\nmark_rattlers = true\n";
    let scene = Scene::parse(text, Path::new("test")).unwrap();
    browser.open(&link(port, text));
    browser.wait_for(Duration::from_secs(60), |_| true);
    let shown = browser.eval("return window.basins.sceneToml();");
    assert_eq!(shown.as_str().unwrap(), scene.to_toml());
    assert!(browser.eval("return window.basins.message();").is_null());
    // The page's own link opens the same scene in a fresh page.
    let again = browser.eval("return window.basins.link();");
    let again = again.as_str().unwrap().to_string();
    assert!(again.contains("#scene="), "{again}");
    browser.open("about:blank");
    browser.open(&again);
    browser.wait_for(Duration::from_secs(60), |_| true);
    let reopened = browser.eval("return window.basins.sceneToml();");
    assert_eq!(reopened.as_str().unwrap(), scene.to_toml());
    let reparsed = Scene::parse(reopened.as_str().unwrap(), Path::new("link")).unwrap();
    assert_eq!(reparsed, scene);
}

#[test]
fn a_malformed_link_is_refused_with_the_parsers_message_and_the_default_scene() {
    let _one = BROWSER.lock().unwrap_or_else(|e| e.into_inner());
    let port = serve(dist());
    let browser = Browser::start();
    let bad = "[system]\nn = 300\nsizes = \"mono\"\n";
    let expected = Scene::parse(bad, Path::new("link"))
        .unwrap_err()
        .to_string();
    browser.open(&link(port, bad));
    browser.wait_for(Duration::from_secs(60), |_| true);
    let message = browser.eval("return window.basins.message();");
    let message = message.as_str().expect("a message for a refused link");
    assert!(
        message.contains(&expected),
        "{message:?} lacks {expected:?}"
    );
    let shown = browser.eval("return document.getElementById('basins-message').textContent;");
    assert_eq!(shown.as_str().unwrap(), message);
    let scene = browser.eval("return window.basins.sceneToml();");
    assert_eq!(scene.as_str().unwrap(), Scene::paper().to_toml());
}

/// WebGPU on SwiftShader: the f32 kernel with the f64 finish in the
/// workers, judged as native f32 is: no pixel determined in both maps
/// (nudged runs agreeing) may differ from the native f64 CPU map
/// (`basins diff`), and most pixels are determined in both.
#[test]
fn the_webgpu_map_differs_from_native_f64_on_no_pixel_determined_in_both() {
    let _one = BROWSER.lock().unwrap_or_else(|e| e.into_inner());
    let text = fig2_text()
        .replace("width = 32", "width = 12")
        .replace("height = 32", "height = 12\nnudges = 4");
    assert!(text.contains("nudges = 4") && text.contains("width = 12"));
    let port = serve(dist());
    let browser = Browser::start_with(&["--enable-unsafe-webgpu"]);
    browser.open(&link_on(port, "gpu", &text));
    let state = browser.wait_for(MAP_PATIENCE, |s| s["finished"] == true);
    let backend = state["backend"].as_str().unwrap();
    assert!(
        backend.starts_with("gpu (") && backend.contains("f32 + f64 finish"),
        "the page did not compute on WebGPU: {state}"
    );
    let page_csv = browser.eval("return window.basins.csv();");
    let page_csv = page_csv.as_str().unwrap();
    assert!(page_csv.contains("# precision: f32"), "{page_csv:.400}");
    let dir = scratch("webgpu");
    let (web, native) = (dir.join("web.csv"), dir.join("native.csv"));
    std::fs::write(&web, page_csv).unwrap();
    std::fs::write(&native, basins_map_csv(&text, "webgpu-native")).unwrap();
    let json = dir.join("diff.json");
    basins(&[
        "diff",
        native.to_str().unwrap(),
        web.to_str().unwrap(),
        "--json",
        json.to_str().unwrap(),
        "-o",
        dir.join("diff.png").to_str().unwrap(),
    ]);
    let diff: Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(diff["changed_determined"]["count"], 0, "{diff}");
    // Pixels both maps computed and found determined (boundary refinement
    // fills the rest, which `basins diff` cannot judge).
    let judged = |csv: &str| -> Vec<Option<bool>> {
        csv.lines()
            .filter(|l| !l.starts_with('#') && !l.starts_with("col,"))
            .map(|l| {
                let f: Vec<&str> = l.split(',').collect();
                (f[16] == "1").then(|| f[14] == "1")
            })
            .collect()
    };
    let native_csv = std::fs::read_to_string(&native).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    let (a, b) = (judged(&native_csv), judged(page_csv));
    let both = a
        .iter()
        .zip(&b)
        .filter(|(x, y)| **x == Some(true) && **y == Some(true))
        .count();
    let computed = a
        .iter()
        .zip(&b)
        .filter(|(x, y)| x.is_some() && y.is_some())
        .count();
    assert!(
        computed > 0 && both * 2 > computed,
        "{both} of {computed} pixels determined in both maps: {diff}"
    );
}

/// `auto` on SwiftShader, a software adapter: the library's rule sends it
/// straight to the Web Workers, measuring nothing, and says why.
#[test]
fn auto_on_a_software_adapter_goes_straight_to_the_workers() {
    let _one = BROWSER.lock().unwrap_or_else(|e| e.into_inner());
    let text = fig2_at(8);
    let port = serve(dist());
    let browser = Browser::start_with(&["--enable-unsafe-webgpu"]);
    browser.open(&link(port, &text));
    let state = browser.wait_for(MAP_PATIENCE, |s| s["finished"] == true);
    let status = state["status"].as_str().unwrap_or_default();
    assert!(status.contains("software"), "{state}");
    assert!(!status.contains("traj/s"), "nothing is measured: {state}");
    let backend = state["backend"].as_str().unwrap();
    assert!(backend.starts_with("cpu (f64"), "{state}");
}

/// `auto` as on a hardware adapter without f64 (`?measure=1` makes
/// SwiftShader stand in for one): both engines are timed on the library's
/// calibration batch, the faster computes the map; the status says both
/// rates, and the choice follows them.
#[test]
fn auto_times_webgpu_against_the_workers_and_takes_the_faster() {
    let _one = BROWSER.lock().unwrap_or_else(|e| e.into_inner());
    let text = fig2_at(8);
    let port = serve(dist());
    let browser = Browser::start_with(&["--enable-unsafe-webgpu"]);
    browser.open(&format!(
        "http://127.0.0.1:{port}/?measure=1#scene={}",
        encode(&text)
    ));
    let state = browser.wait_for(MAP_PATIENCE, |s| {
        s["status"].as_str().is_some_and(|t| t.contains("traj/s"))
    });
    let status = state["status"].as_str().unwrap();
    // "... GPU f32 + f64 finish G traj/s, CPU engine C traj/s on ..."
    let rate_before = |marker: &str| -> f64 {
        let head = &status[..status.find(marker).expect(marker)];
        head.rsplit(' ').next().unwrap().parse().unwrap()
    };
    let gpu = rate_before(" traj/s, CPU engine");
    let cpu = rate_before(" traj/s on ");
    assert!(gpu > 0.0 && cpu > 0.0, "{status}");
    let state = browser.wait_for(MAP_PATIENCE, |s| s["finished"] == true);
    let backend = state["backend"].as_str().unwrap();
    if gpu > cpu {
        assert!(backend.starts_with("gpu ("), "{status}: {state}");
    } else {
        assert!(backend.starts_with("cpu (f64"), "{status}: {state}");
    }
}

#[test]
fn the_browsers_cpu_lanes_are_wasm_simd_and_bitwise_the_scalar_operations() {
    let _one = BROWSER.lock().unwrap_or_else(|e| e.into_inner());
    let port = serve(dist());
    let browser = Browser::start();
    browser.open(&link_on(port, "cpu", &fig2_text()));
    browser.wait_for(MAP_PATIENCE, |s| s.get("backend").is_some());
    // Every lane operation against the scalar one on NaN, infinities, signed
    // zeros and subnormals, in the browser (cargo test runs it natively).
    let lanes = browser.eval("return window.basins.lanes();");
    assert_eq!(lanes["kind"], "simd128 f64x2", "{lanes}");
    assert!(lanes["error"].is_null(), "{lanes}");
    let state = browser.eval("return window.basins.state();");
    assert!(
        state["backend"].as_str().unwrap().contains("simd128"),
        "{state}"
    );
}

/// The page opens the default scene (`basins map`'s, `assets/scenes/fig2-b1.toml`)
/// and lists the library's lessons, each the shipped scene file it names.
#[test]
fn the_page_opens_the_default_scene_and_the_librarys_lessons() {
    let _one = BROWSER.lock().unwrap_or_else(|e| e.into_inner());
    let port = serve(dist());
    let browser = Browser::start();
    browser.open(&format!("http://127.0.0.1:{port}/?backend=cpu"));
    browser.wait_for(MAP_PATIENCE, |s| s.get("backend").is_some());
    let opened = browser.eval("return window.basins.sceneToml();");
    let opened = Scene::parse(opened.as_str().unwrap(), Path::new("page")).unwrap();
    assert_eq!(opened, Scene::paper(), "the page opens the default scene");
    let links = browser.eval(
        "return [...document.querySelectorAll('#basins-lessons a')].map(a => { \
           const body = a.getAttribute('href').slice(1); const out = {}; \
           for (const part of body.split('&')) { const [k, v] = part.split('='); \
             out[k] = decodeURIComponent(v); } \
           return out; });",
    );
    let links = links.as_array().unwrap();
    assert_eq!(links.len(), basins::scene::LESSONS.len(), "{links:?}");
    for (link, lesson) in links.iter().zip(basins::scene::LESSONS) {
        let scene = Scene::parse(link["scene"].as_str().unwrap(), Path::new("link")).unwrap();
        assert_eq!(scene, lesson.scene(), "{}", lesson.file);
        let compare = link.get("compare").and_then(Value::as_str);
        assert_eq!(
            compare.map(|b| b.parse::<f64>().unwrap()),
            lesson.compare_b_tilde,
            "{}",
            lesson.file
        );
        assert_eq!(
            link.get("series").and_then(Value::as_str),
            lesson.series,
            "{}",
            lesson.file
        );
    }
    assert!(
        basins::scene::LESSONS
            .iter()
            .any(|l| l.series.is_some_and(|s| s.starts_with("b_tilde="))),
        "a lesson plays the Fig. 2 damping series"
    );
}

/// A link's `series=` computes the protocol series in the Web Workers and
/// plays it: every frame arrives, and the play control moves through them.
#[test]
fn a_series_link_computes_the_frames_in_workers_and_plays_them() {
    let _one = BROWSER.lock().unwrap_or_else(|e| e.into_inner());
    let text = fig2_at(6);
    let port = serve(dist());
    let browser = Browser::start();
    browser.open(&format!(
        "{}&series={}",
        link_on(port, "cpu", &text),
        encode("b_tilde=0.1,1,10")
    ));
    let state = browser.wait_for(MAP_PATIENCE, |s| s["seriesFrames"].as_u64() == Some(3));
    assert!(state["error"].is_null(), "{state}");
    let first = state["seriesShown"].as_u64().unwrap();
    // Playing: another frame shows within a few frame times, no new task.
    let moved = browser.wait_for(MAP_PATIENCE, |s| {
        s["seriesShown"].as_u64().is_some_and(|k| k != first)
    });
    assert_eq!(moved["seriesFrames"].as_u64(), Some(3));
    let spans = browser.eval("return window.basins.workerSpans();");
    let tasks = spans
        .as_array()
        .unwrap()
        .iter()
        .filter(|s| s[1] == "task")
        .count();
    assert_eq!(tasks, 1, "the series is one worker task: {spans}");
}

/// A pixel's replay is a task of the Web Workers, not of the page's thread:
/// it arrives with its frames, and the workers' log shows the task.
#[test]
fn a_replay_runs_in_a_web_worker() {
    let _one = BROWSER.lock().unwrap_or_else(|e| e.into_inner());
    let text = fig2_at(6);
    let port = serve(dist());
    let browser = Browser::start();
    browser.open(&link_on(port, "cpu", &text));
    browser.wait_for(MAP_PATIENCE, |s| s["finished"] == true);
    browser.eval("window.basins.replay(2, 3); return null;");
    let state = browser.wait_for(MAP_PATIENCE, |s| s["replayFrames"].as_u64().is_some());
    assert!(state["replayFrames"].as_u64().unwrap() > 2, "{state}");
    let spans = browser.eval("return window.basins.workerSpans();");
    let tasks: Vec<&Value> = spans
        .as_array()
        .unwrap()
        .iter()
        .filter(|s| s[1] == "task")
        .collect();
    assert_eq!(tasks.len(), 1, "one task in the workers: {spans}");
    assert!(tasks[0][4].as_f64().is_some(), "the task answered: {spans}");
}
