package org.plasys.demo.state

import kotlinx.coroutines.flow.MutableStateFlow
import kotlinx.coroutines.flow.StateFlow
import kotlinx.coroutines.flow.asStateFlow

/** The runtime permissions the app may ask for (the manifest names, as strings: no android.*). */
enum class AppPermission(val manifestName: String) {
    BLUETOOTH_SCAN("android.permission.BLUETOOTH_SCAN"),
    BLUETOOTH_CONNECT("android.permission.BLUETOOTH_CONNECT"),
    FINE_LOCATION("android.permission.ACCESS_FINE_LOCATION"),

    /** Asked together with [FINE_LOCATION]: Android 12+ ignores a request for fine location alone. */
    COARSE_LOCATION("android.permission.ACCESS_COARSE_LOCATION"),
    POST_NOTIFICATIONS("android.permission.POST_NOTIFICATIONS"),
}

/** One system prompt of the flow, with what the user reads before it and after a denial. */
data class PermissionStep(
    val kind: Kind,
    /** What the system prompt asks for (one dialog; Android groups these). */
    val permissions: List<AppPermission>,
    /** The permission that decides whether the step is done. */
    val decisive: AppPermission,
    /** Whether the app cannot record from the module without it (demo mode still works). */
    val required: Boolean,
    /** Shown before the system prompt: why the app asks. */
    val explanation: String,
    /** Shown after a denial: what does not work without it. */
    val withoutIt: String,
) {
    enum class Kind { NEARBY_DEVICES, LOCATION, NOTIFICATIONS }
}

/** The Bluetooth adapter as the platform reports it. */
enum class BluetoothAdapterState { ON, OFF, ABSENT }

/**
 * Where the permission flow reads the platform's answers. On Android: `Build.VERSION.SDK_INT`,
 * `checkSelfPermission`, `shouldShowRequestPermissionRationale`, the `BluetoothAdapter` and
 * `LocationManager.isLocationEnabled`; in tests, a fake.
 */
interface PermissionSource {
    /** The Android API level. */
    val sdkInt: Int

    /** Whether [permission] is granted now. */
    fun isGranted(permission: AppPermission): Boolean

    /**
     * The platform's `shouldShowRequestPermissionRationale`: after a denial, true when the system
     * will show its dialog again, false when it will not ("don't ask again", or denied twice).
     */
    fun shouldShowRationale(permission: AppPermission): Boolean

    /** The Bluetooth adapter's state. */
    fun bluetooth(): BluetoothAdapterState

    /** Whether the system's location setting is on (Bluetooth scans need it before Android 12). */
    fun locationServicesOn(): Boolean
}

/** The screen the permission flow shows. One phase, with its data: never a set of booleans. */
sealed interface PermissionState {
    /** Not started yet. */
    data object NotStarted : PermissionState

    /** Why the app asks, before the system prompt. Actions: continue ([PermissionFlow.proceed]); "not now" when not required. */
    data class Explain(val step: PermissionStep) : PermissionState

    /** The system prompt is up (the UI launches it for [step]'s permissions and reports back). */
    data class Asking(val step: PermissionStep) : PermissionState

    /**
     * The user said no. Way forward: ask again when the system still shows its dialog, else open
     * the app's settings; continue without it when not required; demo mode when required.
     */
    data class Denied(val step: PermissionStep, val canAskAgain: Boolean) : PermissionState

    /** Bluetooth is off: the system's enable request, or demo mode. */
    data object BluetoothOff : PermissionState

    /** The phone has no Bluetooth LE: demo mode only. */
    data object NoBluetooth : PermissionState

    /** Before Android 12 a Bluetooth scan needs the location setting on: open it. */
    data object LocationServicesOff : PermissionState

    /** Everything needed is granted (or skipped): the app can scan and record. */
    data class Ready(val skipped: Set<PermissionStep.Kind>, val demoMode: Boolean) : PermissionState
}

/**
 * The permission flow of the pair screen: which system prompts are needed on this Android
 * version, an explanation before each, a way forward after each denial, and Bluetooth's state.
 * Plain Kotlin: the platform's answers come from a [PermissionSource].
 *
 * What is asked, by API level (choices written down in android-demo/README.md):
 * - 31+ (Android 12): "Nearby devices" (BLUETOOTH_SCAN, declared `neverForLocation`, and
 *   BLUETOOTH_CONNECT), required. Location is optional: it only feeds GPS into trips.
 * - 24..30: location (fine) is required, because the platform delivers BLE scan results only
 *   with it and with the location setting on; Bluetooth itself is an install-time permission.
 * - 33+ (Android 13): notifications, optional (the recording notification with its stop button;
 *   recording works without it).
 * - Demo mode (the simulated module) needs no Bluetooth and no location: only notifications.
 */
class PermissionFlow(
    private val source: PermissionSource,
    private val settings: Settings,
) {
    private val _state = MutableStateFlow<PermissionState>(PermissionState.NotStarted)

    /** The current screen. */
    val state: StateFlow<PermissionState> = _state.asStateFlow()

    private val skipped = mutableSetOf<PermissionStep.Kind>()

    /** The steps this phone needs, in the order they are asked. */
    fun plan(): List<PermissionStep> = planFor(source.sdkInt, settings.demoMode)

    /** Starts the flow, or re-reads the platform (on resume, after the settings screen). */
    fun refresh() {
        if (_state.value is PermissionState.Asking) return // the prompt's answer is on its way
        _state.value = evaluate()
    }

    /** The user read the explanation (or the denial) and wants the system prompt. */
    fun proceed() {
        when (val s = _state.value) {
            is PermissionState.Explain -> _state.value = PermissionState.Asking(s.step)
            is PermissionState.Denied ->
                // Asked again only when the system will show its dialog; otherwise the UI opens
                // the app's settings and calls refresh() when the user comes back.
                if (s.canAskAgain) _state.value = PermissionState.Asking(s.step)
            else -> Unit
        }
    }

    /**
     * The system prompt's answer ([granted] by permission; empty when the prompt was
     * interrupted, as Android reports a cancelled request).
     */
    fun onPromptResult(granted: Map<AppPermission, Boolean>) {
        val s = _state.value as? PermissionState.Asking ?: return
        _state.value = when {
            granted.isEmpty() && !source.isGranted(s.step.decisive) -> PermissionState.Explain(s.step)
            source.isGranted(s.step.decisive) -> evaluate()
            else -> PermissionState.Denied(
                s.step,
                canAskAgain = s.step.permissions.any { source.shouldShowRationale(it) },
            )
        }
    }

    /** "Not now" / "continue without": only for a step that is not required. */
    fun skip() {
        val step = when (val s = _state.value) {
            is PermissionState.Explain -> s.step
            is PermissionState.Denied -> s.step
            else -> return
        }
        if (step.required) return
        skipped += step.kind
        _state.value = evaluate()
    }

    /** Switches demo mode on (the simulated module: no Bluetooth, no location needed). */
    fun useDemoMode() {
        settings.demoMode = true
        _state.value = evaluate()
    }

    /** Switches demo mode off (back to the real module; its permissions are asked). */
    fun useRealModule() {
        settings.demoMode = false
        _state.value = evaluate()
    }

    private fun evaluate(): PermissionState {
        val demo = settings.demoMode
        for (step in planFor(source.sdkInt, demo)) {
            if (source.isGranted(step.decisive) || step.kind in skipped) continue
            return PermissionState.Explain(step)
        }
        if (!demo) {
            when (source.bluetooth()) {
                BluetoothAdapterState.ABSENT -> return PermissionState.NoBluetooth
                BluetoothAdapterState.OFF -> return PermissionState.BluetoothOff
                BluetoothAdapterState.ON -> Unit
            }
            if (source.sdkInt < ANDROID_12 && !source.locationServicesOn()) {
                return PermissionState.LocationServicesOff
            }
        }
        return PermissionState.Ready(skipped.toSet(), demo)
    }

    companion object {
        /** Android 12: the Nearby-devices permissions. */
        const val ANDROID_12 = 31

        /** Android 13: the notification permission. */
        const val ANDROID_13 = 33

        /** The steps for API level [sdkInt], in the order they are asked. */
        fun planFor(sdkInt: Int, demoMode: Boolean): List<PermissionStep> = buildList {
            if (!demoMode && sdkInt >= ANDROID_12) add(NEARBY_DEVICES)
            if (!demoMode) add(if (sdkInt >= ANDROID_12) LOCATION_FOR_GPS else LOCATION_FOR_SCAN)
            if (sdkInt >= ANDROID_13) add(NOTIFICATIONS)
        }

        private val NEARBY_DEVICES = PermissionStep(
            PermissionStep.Kind.NEARBY_DEVICES,
            listOf(AppPermission.BLUETOOTH_SCAN, AppPermission.BLUETOOTH_CONNECT),
            decisive = AppPermission.BLUETOOTH_CONNECT,
            required = true,
            explanation = "PLASYS talks to your shoe module over Bluetooth. Android calls this " +
                "\"Nearby devices\". It is used only to find and connect to the module, never to locate you.",
            withoutIt = "Without it the app cannot find or record from your shoe module. " +
                "Demo mode works without it.",
        )
        private val LOCATION_FOR_GPS = PermissionStep(
            PermissionStep.Kind.LOCATION,
            listOf(AppPermission.FINE_LOCATION, AppPermission.COARSE_LOCATION),
            decisive = AppPermission.FINE_LOCATION,
            required = false,
            explanation = "With precise location, the phone's GPS is added to your trips: it places " +
                "the path on a map and lets calibration walks learn your stride. Trips are stored on this phone only.",
            withoutIt = "Trips are still recorded from the shoe module alone, in metres from the start, " +
                "and the guided calibration walk is not available (the known-distance walk is).",
        )
        private val LOCATION_FOR_SCAN = PermissionStep(
            PermissionStep.Kind.LOCATION,
            listOf(AppPermission.FINE_LOCATION, AppPermission.COARSE_LOCATION),
            decisive = AppPermission.FINE_LOCATION,
            required = true,
            explanation = "On this Android version, finding Bluetooth devices needs the location " +
                "permission. PLASYS also adds the phone's GPS to your trips. Trips are stored on this phone only.",
            withoutIt = "Without it Android does not let the app find your shoe module. " +
                "Demo mode works without it.",
        )
        private val NOTIFICATIONS = PermissionStep(
            PermissionStep.Kind.NOTIFICATIONS,
            listOf(AppPermission.POST_NOTIFICATIONS),
            decisive = AppPermission.POST_NOTIFICATIONS,
            required = false,
            explanation = "While a trip records, a notification shows the distance and a Stop button, " +
                "so the trip keeps going with the screen off.",
            withoutIt = "Trips still record in the background, but the distance and the Stop button " +
                "are only in the app.",
        )
    }
}
