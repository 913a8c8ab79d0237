//! Android only: the JNI entry point that initialises btleplug's Android backend.
//!
//! btleplug on Android talks to the platform's Bluetooth through Java classes (shipped in
//! btleplug's `src/droidplug/java`; the app adds them to its build) and needs a JNI
//! environment from a thread whose class loader sees the app's classes. JNA, which the UniFFI
//! Kotlin bindings load the library with, never calls `JNI_OnLoad`, so the app calls this once
//! at start-up, from its main thread, before any scan or live trip on a real module:
//!
//! ```kotlin
//! package org.plasys.mobile
//! object PlasysAndroid {
//!     init { System.loadLibrary("plasys_mobile") }
//!     @JvmStatic external fun nativeInit()
//! }
//! ```
//!
//! A failure is thrown as a `java.lang.RuntimeException` with the reason.

/// Why the Android initialisation failed.
#[derive(Debug, thiserror::Error)]
enum InitError {
    /// JNI failed.
    #[error("JNI: {0}")]
    Jni(#[from] jni::errors::Error),
    /// btleplug's Android backend refused to start.
    #[error("Bluetooth initialisation failed: {0}")]
    Bluetooth(String),
}

/// `org.plasys.mobile.PlasysAndroid.nativeInit()`: initialises btleplug's Android backend.
#[allow(unsafe_code)] // `no_mangle`: the JNI symbol the JVM looks up by name.
#[no_mangle]
pub extern "system" fn Java_org_plasys_mobile_PlasysAndroid_nativeInit<'local>(
    mut env: jni::EnvUnowned<'local>,
    _class: jni::objects::JClass<'local>,
) {
    env.with_env(|env| -> Result<(), InitError> {
        btleplug::platform::init(env).map_err(|e| InitError::Bluetooth(e.to_string()))?;
        tracing::info!("btleplug Android backend initialised");
        Ok(())
    })
    .resolve::<jni::errors::ThrowRuntimeExAndDefault>()
}
