package org.plasys.mobile

/**
 * The library's Android entry point: `Java_org_plasys_mobile_PlasysAndroid_nativeInit` in
 * plasys-mobile (`src/android.rs`) initialises btleplug's Android backend with a JNI env from
 * the calling thread. JNA, which the generated bindings load the library with, never calls
 * `JNI_OnLoad`, so the app calls [init] once, on the main thread (whose class loader sees
 * btleplug's Java classes), before any scan or live trip on a real module. The class name is
 * fixed by that JNI symbol.
 */
object PlasysAndroid {
    @Volatile
    private var done = false

    /** Loads the library (the same `libplasys_mobile.so` JNA uses) and runs its JNI init, once. */
    @Synchronized
    fun init() {
        if (done) return
        System.loadLibrary("plasys_mobile")
        nativeInit()
        done = true
    }

    @JvmStatic
    private external fun nativeInit()
}
