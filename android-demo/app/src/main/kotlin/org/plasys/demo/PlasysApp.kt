package org.plasys.demo

import android.app.Application
import android.util.Log
import kotlinx.coroutines.CoroutineScope
import kotlinx.coroutines.Dispatchers
import kotlinx.coroutines.SupervisorJob
import org.plasys.demo.library.LibraryGateway
import org.plasys.demo.platform.AndroidClock
import org.plasys.demo.platform.PrefsSettings
import org.plasys.demo.state.CalibratePresenter
import org.plasys.demo.state.HistoryPresenter
import org.plasys.demo.state.LivePresenter
import org.plasys.demo.state.PairPresenter
import org.plasys.demo.state.PlasysGateway
import org.plasys.demo.state.Settings
import org.plasys.mobile.PlasysAndroid

/**
 * The app: opens the PLASYS library once on the app's files directory, initialises its
 * Android Bluetooth backend once (the JNI init function; JNA never calls `JNI_OnLoad`), and
 * holds the presenters for the app's lifetime, so that a live trip outlives its Activity.
 */
open class PlasysApp : Application() {
    /** Presenter work runs here (the main thread; the gateway moves blocking calls off it). */
    val appScope: CoroutineScope = CoroutineScope(SupervisorJob() + Dispatchers.Main.immediate)

    lateinit var settings: Settings
        private set
    lateinit var gateway: PlasysGateway
        private set
    lateinit var pair: PairPresenter
        private set
    lateinit var live: LivePresenter
        private set
    lateinit var history: HistoryPresenter
        private set
    lateinit var calibrate: CalibratePresenter
        private set

    /** Why Bluetooth could not be initialised, if it could not (demo mode still works). */
    var bluetoothInitError: String? = null
        private set

    override fun onCreate() {
        super.onCreate()
        bluetoothInitError = try {
            initBluetooth()
            null
        } catch (e: RuntimeException) {
            Log.w(TAG, "Bluetooth backend not initialised: ${e.message}")
            e.message ?: e.toString()
        } catch (e: UnsatisfiedLinkError) {
            // The library was built without its Android init function (or not for this ABI).
            Log.w(TAG, "Bluetooth backend not available: ${e.message}")
            e.message ?: e.toString()
        }
        settings = PrefsSettings(this)
        gateway = openGateway(filesDir.absolutePath)
        pair = PairPresenter(gateway, settings, appScope)
        live = LivePresenter(gateway, settings, AndroidClock, appScope)
        history = HistoryPresenter(gateway, appScope)
        calibrate = CalibratePresenter(gateway, settings, AndroidClock, appScope)
    }

    /** Initialises the library's Android Bluetooth backend (once, on the main thread). */
    protected open fun initBluetooth() = PlasysAndroid.init()

    /** Opens the library on [dataDir] (the seam a test application can replace). */
    protected open fun openGateway(dataDir: String): PlasysGateway = LibraryGateway.open(dataDir)

    private companion object {
        const val TAG = "PLASYS"
    }
}
