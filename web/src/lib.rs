//! hevlab's web app: a Leptos client-side page that runs `sim-core` in the browser.
//!
//! The logic lives in [`view_model`] (plain Rust, unit-tested natively); the components in
//! `app` (wasm32 only) just bind it, and `browser` holds the few calls into the browser's APIs.
#![warn(missing_docs)]

pub mod view_model;

#[cfg(target_arch = "wasm32")]
mod app;
#[cfg(target_arch = "wasm32")]
mod browser;

/// Entry point, run by `init()` in `index.html`: mounts the app on `<body>`.
#[cfg(target_arch = "wasm32")]
#[wasm_bindgen::prelude::wasm_bindgen(start)]
pub fn start() {
    console_error_panic_hook::set_once();
    if let Some(loading) = leptos::prelude::document().get_element_by_id("loading") {
        loading.remove();
    }
    leptos::mount::mount_to_body(app::App);
}
