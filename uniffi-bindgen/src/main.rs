//! UniFFI's bindgen CLI, run in library mode on the built `plasys-mobile` cdylib:
//! `cargo run -p uniffi-bindgen -- generate --library target/debug/libplasys_mobile.so
//! --language kotlin --out-dir DIR`. A separate crate so that the app's library does not carry
//! the bindgen code.

fn main() {
    uniffi::uniffi_bindgen_main()
}
