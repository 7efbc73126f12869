//! The Files panel in a browser: a file is saved as a download, and a scene
//! is opened through a file picker (its text arrives a moment later).

use std::cell::RefCell;
use std::rc::Rc;

use basins::error::BasinsError;
use basins::explore::app::Files;
use eframe::egui;
use wasm_bindgen::JsCast;
use wasm_bindgen::prelude::*;
use web_sys::{Blob, BlobPropertyBag, HtmlAnchorElement, HtmlInputElement, Url};

fn js_error(what: &str, e: JsValue) -> BasinsError {
    BasinsError::invalid(format!("{what}: {e:?}"))
}

/// Downloads and the file picker; what the picker read waits in `opened`.
pub struct BrowserFiles {
    opened: Rc<RefCell<Option<(String, String)>>>,
    ctx: egui::Context,
}

impl BrowserFiles {
    pub fn new(ctx: &egui::Context) -> BrowserFiles {
        BrowserFiles {
            opened: Rc::default(),
            ctx: ctx.clone(),
        }
    }
}

/// Offer `bytes` as a download named `name`.
pub fn download(name: &str, bytes: &[u8], mime: &str) -> Result<(), BasinsError> {
    let document = web_sys::window()
        .and_then(|w| w.document())
        .ok_or_else(|| BasinsError::invalid("no document to download from"))?;
    let parts = js_sys::Array::of1(&js_sys::Uint8Array::from(bytes));
    let options = BlobPropertyBag::new();
    options.set_type(mime);
    let blob = Blob::new_with_u8_array_sequence_and_options(&parts, &options)
        .map_err(|e| js_error("a download", e))?;
    let url = Url::create_object_url_with_blob(&blob).map_err(|e| js_error("a download", e))?;
    let anchor: HtmlAnchorElement = document
        .create_element("a")
        .map_err(|e| js_error("a download", e))?
        .unchecked_into();
    anchor.set_href(&url);
    anchor.set_download(name);
    anchor.click();
    Url::revoke_object_url(&url).map_err(|e| js_error("a download", e))
}

fn mime_of(name: &str) -> &'static str {
    match name.rsplit('.').next() {
        Some("png") => "image/png",
        Some("csv") => "text/csv",
        Some("toml") => "application/toml",
        _ => "application/octet-stream",
    }
}

impl Files for BrowserFiles {
    fn save(&self, name: &str, bytes: Vec<u8>) -> Result<(), BasinsError> {
        download(name, &bytes, mime_of(name))
    }

    fn choose(&self) {
        let Some(document) = web_sys::window().and_then(|w| w.document()) else {
            return;
        };
        let Ok(input) = document.create_element("input") else {
            return;
        };
        let input: HtmlInputElement = input.unchecked_into();
        input.set_type("file");
        input.set_accept(".toml,text/plain");
        let (opened, ctx) = (Rc::clone(&self.opened), self.ctx.clone());
        let picker = input.clone();
        let on_change = Closure::once_into_js(move || {
            let Some(file) = picker.files().and_then(|f| f.get(0)) else {
                return;
            };
            let name = file.name();
            wasm_bindgen_futures::spawn_local(async move {
                let text = wasm_bindgen_futures::JsFuture::from(file.text()).await;
                let text = match text {
                    Ok(t) => t.as_string().unwrap_or_default(),
                    Err(e) => format!("# cannot read {name}: {e:?}"),
                };
                *opened.borrow_mut() = Some((name, text));
                ctx.request_repaint();
            });
        });
        input.set_onchange(Some(on_change.unchecked_ref()));
        input.click();
    }

    fn dropped(&self, file: egui::DroppedFileHandle) {
        let (opened, ctx) = (Rc::clone(&self.opened), self.ctx.clone());
        wasm_bindgen_futures::spawn_local(async move {
            let name = file.path().display().to_string();
            let text = match file.bytes_async().await {
                Ok(bytes) => String::from_utf8_lossy(&bytes).into_owned(),
                Err(e) => format!("# cannot read {name}: {e}"),
            };
            *opened.borrow_mut() = Some((name, text));
            ctx.request_repaint();
        });
    }

    fn opened(&self) -> Option<(String, String)> {
        self.opened.borrow_mut().take()
    }
}
