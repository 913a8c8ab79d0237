package org.plasys.demo.platform

import android.Manifest
import android.annotation.SuppressLint
import android.app.Activity
import android.bluetooth.BluetoothManager
import android.content.Context
import android.content.pm.PackageManager
import android.location.Location
import android.location.LocationListener
import android.location.LocationManager
import android.os.Build
import android.os.Looper
import android.os.SystemClock
import org.plasys.demo.state.AppPermission
import org.plasys.demo.state.BluetoothAdapterState
import org.plasys.demo.state.MonotonicClock
import org.plasys.demo.state.PermissionSource
import org.plasys.demo.state.PhoneFix
import org.plasys.demo.state.Settings

/** The permission flow's answers from the platform. [activity] gives the rationale answer. */
class AndroidPermissionSource(private val context: Context, private val activity: () -> Activity?) : PermissionSource {
    override val sdkInt: Int get() = Build.VERSION.SDK_INT

    override fun isGranted(permission: AppPermission): Boolean =
        when {
            // Before these permissions existed, they are implied by the install-time ones.
            permission == AppPermission.POST_NOTIFICATIONS && sdkInt < Build.VERSION_CODES.TIRAMISU -> true
            (permission == AppPermission.BLUETOOTH_SCAN || permission == AppPermission.BLUETOOTH_CONNECT) &&
                sdkInt < Build.VERSION_CODES.S -> true
            else -> context.checkSelfPermission(permission.manifestName) == PackageManager.PERMISSION_GRANTED
        }

    override fun shouldShowRationale(permission: AppPermission): Boolean =
        activity()?.shouldShowRequestPermissionRationale(permission.manifestName) ?: false

    override fun bluetooth(): BluetoothAdapterState {
        if (!context.packageManager.hasSystemFeature(PackageManager.FEATURE_BLUETOOTH_LE)) return BluetoothAdapterState.ABSENT
        val adapter = context.getSystemService(BluetoothManager::class.java)?.adapter ?: return BluetoothAdapterState.ABSENT
        return if (adapter.isEnabled) BluetoothAdapterState.ON else BluetoothAdapterState.OFF
    }

    override fun locationServicesOn(): Boolean {
        val lm = context.getSystemService(LocationManager::class.java) ?: return false
        return if (sdkInt >= Build.VERSION_CODES.P) lm.isLocationEnabled else lm.isProviderEnabled(LocationManager.GPS_PROVIDER)
    }
}

/** Settings kept in the app's SharedPreferences. */
class PrefsSettings(context: Context) : Settings {
    private val prefs = context.getSharedPreferences("plasys", Context.MODE_PRIVATE)
    override var demoMode: Boolean
        get() = prefs.getBoolean(KEY_DEMO, false)
        set(value) {
            prefs.edit().putBoolean(KEY_DEMO, value).apply()
        }
    override var demoModuleId: String?
        get() = prefs.getString(KEY_DEMO_MODULE, null)
        set(value) {
            prefs.edit().putString(KEY_DEMO_MODULE, value).apply()
        }

    private companion object {
        const val KEY_DEMO = "demo_mode"
        const val KEY_DEMO_MODULE = "demo_module_id"
    }
}

/** The phone's monotonic clock, the time base of `Location.getElapsedRealtimeNanos()`. */
object AndroidClock : MonotonicClock {
    override fun elapsedRealtimeNanos(): Long = SystemClock.elapsedRealtimeNanos()
}

/**
 * The phone's GPS (the LocationManager GPS provider, one fix a second) while started. Each fix
 * keeps its `getElapsedRealtimeNanos()` time, so its age is known when it reaches the trip.
 */
class GpsFeed(private val context: Context, private val onFix: (PhoneFix) -> Unit) {
    private val manager = context.getSystemService(LocationManager::class.java)
    private val listener = LocationListener { location: Location ->
        onFix(
            PhoneFix(
                elapsedRealtimeNanos = location.elapsedRealtimeNanos,
                latDeg = location.latitude,
                lonDeg = location.longitude,
                altM = if (location.hasAltitude()) location.altitude else 0.0,
                hAccM = if (location.hasAccuracy()) location.accuracy.toDouble() else Double.NaN,
                // The receiver's Doppler velocity: the library uses the course as a heading
                // measurement on straight stretches.
                speedMps = if (location.hasSpeed()) location.speed.toDouble() else null,
                speedAccMps = if (location.hasSpeedAccuracy()) location.speedAccuracyMetersPerSecond.toDouble() else null,
                bearingDeg = if (location.hasBearing()) location.bearing.toDouble() else null,
                bearingAccDeg = if (location.hasBearingAccuracy()) location.bearingAccuracyDegrees.toDouble() else null,
            ),
        )
    }
    private var running = false

    /** Whether the app may use precise location. */
    fun permitted(): Boolean =
        context.checkSelfPermission(Manifest.permission.ACCESS_FINE_LOCATION) == PackageManager.PERMISSION_GRANTED

    /** Starts listening (no-op without permission or GPS provider); true when listening. */
    @SuppressLint("MissingPermission") // checked by permitted()
    fun start(): Boolean {
        if (running) return true
        val lm = manager ?: return false
        if (!permitted() || !lm.allProviders.contains(LocationManager.GPS_PROVIDER)) return false
        lm.requestLocationUpdates(LocationManager.GPS_PROVIDER, GPS_INTERVAL_MS, 0f, listener, Looper.getMainLooper())
        running = true
        return true
    }

    /** Stops listening. */
    fun stop() {
        if (!running) return
        manager?.removeUpdates(listener)
        running = false
    }

    private companion object {
        const val GPS_INTERVAL_MS = 1000L
    }
}
