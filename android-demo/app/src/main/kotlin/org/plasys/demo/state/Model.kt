package org.plasys.demo.state

/*
 * The values the screens show, in the app's own terms. They are plain Kotlin (no android.*),
 * SI units inside with the unit in the name, and they are filled from the library's records by
 * the gateway (LibraryGateway.kt): the presenters never see a generated binding type, so a
 * change in the bindings is absorbed in one file.
 */

/** A PLASYS shoe module seen by a scan. */
data class FoundModule(
    /** The module's device id (16 hex digits), what pairing remembers. */
    val id: String,
    /** The name it advertises, if any. */
    val name: String?,
    /** Received signal strength, dBm (null when the platform did not report it). */
    val rssiDbm: Int?,
)

/** The module the app is paired with. */
data class PairedModule(
    /** Device id (16 hex digits). */
    val id: String,
    /** Its name when it was paired, if it advertised one. */
    val name: String?,
)

/** Where a live trip's samples come from. */
sealed interface TripSource {
    /** The paired shoe module over Bluetooth LE. */
    data object PairedModule : TripSource

    /**
     * The simulated module (demo mode: the whole app works without hardware), with the link
     * faults a real walk has: a few percent of notifications lost and short disconnects.
     */
    data class Simulated(
        /** Length of the simulated walk, m. */
        val distanceM: Double = DEFAULT_DEMO_DISTANCE_M,
        /** Seed of the simulation (the same seed gives the same walk). */
        val seed: Long = 1,
        /** Module seconds per real second (1 = real time, as a walk is). */
        val pace: Double = 1.0,
        /** Notifications lost on the simulated link, %. */
        val lossPct: Double = 2.0,
        /** Disconnects: when (module time, s) and for how long (s), pairwise. */
        val disconnectAtS: List<Double> = listOf(20.0),
        val disconnectForS: List<Double> = listOf(1.0),
        /**
         * Whether the simulation brings its own GPS fixes (along the simulated walk). While it
         * does, the phone's own fixes (of wherever the phone really is) are not fed in.
         */
        val feedGps: Boolean = true,
    ) : TripSource

    companion object {
        /** The demo walk's length when nothing else is chosen, m (a loop around a block). */
        const val DEFAULT_DEMO_DISTANCE_M = 120.0
    }
}

/** A GPS fix from the phone, stamped with the phone's monotonic clock. */
data class PhoneFix(
    /** `Location.getElapsedRealtimeNanos()` of the fix, ns since boot. */
    val elapsedRealtimeNanos: Long,
    /** Latitude, degrees (WGS84). */
    val latDeg: Double,
    /** Longitude, degrees (WGS84). */
    val lonDeg: Double,
    /** Altitude above the WGS84 ellipsoid, m (0 when the fix has none). */
    val altM: Double,
    /** Horizontal accuracy, 1 sigma, m. */
    val hAccM: Double,
    /** Doppler speed over ground, m/s, when the fix has one. */
    val speedMps: Double? = null,
    /** Its accuracy (68 %), m/s, when known. */
    val speedAccMps: Double? = null,
    /** Course over ground, degrees from north, when the fix has one. */
    val bearingDeg: Double? = null,
    /** Its accuracy (68 %), degrees, when known. */
    val bearingAccDeg: Double? = null,
)

/** The state of the link to the module, as the library reports it. */
sealed interface LinkPhase {
    /** Looking for the module or connecting to it. */
    data object Connecting : LinkPhase

    /** Connected and receiving samples. */
    data class Streaming(val moduleName: String?) : LinkPhase

    /** The link dropped; the trip goes on and the library is reconnecting. */
    data class Reconnecting(val attempt: Int, val reason: String) : LinkPhase

    /** The library gave up reconnecting; the trip is kept up to here (stop to finish it). */
    data class Lost(val reason: String) : LinkPhase
}

/** How good the phone's GPS is for the fusion. */
/** What the live GPS / foot-navigation fusion is doing, in words. */
enum class FusionPhase(val label: String) {
    /** No GPS yet: foot navigation only. */
    OFF("foot navigation only"),

    /** Fixes arrive; waiting for enough good ones to place the trip. */
    WAITING("waiting for enough good fixes"),

    /** GPS and foot navigation are fused. */
    FUSING("fused with GPS"),

    /** GPS lost: carrying on with what this trip's GPS taught. */
    COASTING("GPS lost, coasting"),
}

enum class GpsQuality {
    /** No fix has arrived (or the last one is too old). */
    NONE,

    /** Fixes arrive but too coarse for the fusion to use. */
    POOR,

    /** Usable fixes. */
    GOOD,
}

/** What one live update says (one event from the library's trip listener). */
sealed interface LiveEvent {
    /** A new position of the walker. */
    data class Position(
        /** Trip time, s (from the first sample; time comes with the data). */
        val tS: Double,
        /** East of the start, m. */
        val eastM: Double,
        /** North of the start, m. */
        val northM: Double,
        /** Horizontal 1-sigma uncertainty, m. */
        val sigmaM: Double,
        /** Distance walked so far, m: the same number that is stored when the trip stops. */
        val distanceM: Double,
    ) : LiveEvent

    /** A body step. */
    data class Step(val tS: Double, val steps: Int) : LiveEvent

    /** The link changed state or its counters moved. */
    data class Link(
        val phase: LinkPhase,
        /** Samples known lost so far. */
        val lostSamples: Long,
        /** Frames rejected as corrupt so far. */
        val corruptFrames: Long,
        /** Time without samples so far, s. */
        val gapS: Double,
    ) : LiveEvent

    /** GPS quality and whether the fusion is using it. */
    data class Gps(
        val quality: GpsQuality,
        /** Horizontal accuracy of the last fix, m (null when none). */
        val hAccM: Double?,
        /** Whether the navigation fusion is using GPS now. */
        val usedByFusion: Boolean,
        /** What the GPS / foot-navigation fusion is doing. */
        val fusion: FusionPhase = if (usedByFusion) FusionPhase.FUSING else FusionPhase.OFF,
        /** Fixes the fusion accepted so far. */
        val accepted: Int = 0,
        /** Fixes it rejected so far. */
        val rejected: Int = 0,
        /** Whether the module's learned profile corrects this trip. */
        val profileApplied: Boolean = false,
    ) : LiveEvent

    /**
     * The fusion moved positions it had already delivered (it anchored the trip on GPS, or
     * put it back after an outage): [points] is the whole fused track as now placed, one
     * point per fused stride, and replaces the path drawn up to its last point.
     */
    data class TrackRevised(val revision: Long, val points: List<TrackPoint>) : LiveEvent
}

/** What a finished live trip stored. */
data class TripSummary(
    val tripId: Long,
    /** Stored distance, m. */
    val distanceM: Double,
    val steps: Int,
    val strides: Int,
    /** Duration, s. */
    val durationS: Double,
    /** Link counters of the whole trip. */
    val lostSamples: Long,
    val disconnects: Int,
    /** Time not navigated (link gaps), s. */
    val gapS: Double,
)

/** The life of a stored trip. */
enum class TripState {
    RECORDING,
    FINISHED,

    /** The recording stopped without finishing (crash, app killed): frames up to then are kept. */
    INTERRUPTED,
}

/** One row of the history list. */
data class TripRow(
    val id: Long,
    val state: TripState,
    /** Wall-clock start, Unix time, s. */
    val startedAtUnixS: Double,
    /** Distance, m (null until finished or reprocessed). */
    val distanceM: Double?,
    /** Duration, s (null until finished). */
    val durationS: Double?,
    val steps: Int?,
    /** Navigation method: the live one in the list; the newest track's in a [TripDetail]. */
    val method: String,
)

/** A point of a stored track (one stride end), local metres from the start. */
data class TrackPoint(
    val tS: Double,
    val eastM: Double,
    val northM: Double,
    /** Horizontal 1-sigma uncertainty, m. */
    val sigmaM: Double,
)

/** A trip with its track and link summary. */
data class TripDetail(
    val row: TripRow,
    val strides: Int?,
    /** Time not navigated (link gaps), s. */
    val gapS: Double?,
    val lostSamples: Long,
    val corruptFrames: Long,
    val disconnects: Int,
    val gpsFixes: Long,
    /** The newest track's points (empty for an interrupted trip never reprocessed). */
    val track: List<TrackPoint>,
    /** Methods the trip can be reprocessed with. */
    val methods: List<String>,
)

/** Export formats offered in the history. */
enum class ExportFormat(val extension: String, val mimeType: String) {
    GPX("gpx", "application/gpx+xml"),
    GEOJSON("geojson", "application/geo+json"),
}

/** An exported trip, ready to be written and shared. */
data class ExportedTrip(val fileName: String, val mimeType: String, val text: String)

/** The walker's learned profile (from calibration walks). */
data class Profile(
    /** The module it belongs to: its device id, or "default" (the user's earlier profile). */
    val moduleId: String,
    /** False until a walk taught it: the library's defaults are used. */
    val calibrated: Boolean,
    /** True when the module has no profile of its own yet and this is the one it starts from. */
    val inherited: Boolean,
    /** Scale applied to the inertial distance at a normal pace (1.0 = uncalibrated). */
    val distanceScale: Double,
    /** Calibration walks that taught it. */
    val walks: Int,
    /** Metres walked in the walks that taught it, m. */
    val metresWalked: Double,
    /** Guided walks offered that did not teach it. */
    val walksRefused: Int,
    /** Human-readable lines describing the profile (what was learned, per pace, the drift). */
    val details: List<String>,
) {
    /** Whether nothing has been learned yet. */
    val isDefault: Boolean get() = !calibrated
}

/** Where a calibration walk is, in the screen's words (never colour alone). */
enum class CalibrationPhase(val label: String) {
    /** Guided walk: waiting for good GPS before walking. */
    CHECKING_GPS("Checking GPS"),

    /** Walking; the library is learning. */
    WALKING("Walking"),

    /** Known well enough (guided) or the distance walked (known-distance): the walker may stop. */
    DONE("Enough: you can stop and press Finish"),
}

/** Live progress of a calibration walk. */
data class CalibrationProgress(
    val phase: CalibrationPhase,
    /** Walk time, s. */
    val tS: Double,
    /**
     * Distance that counts so far, m: walked with good GPS (guided walk), or the inertial
     * distance walked (known-distance walk).
     */
    val distanceM: Double,
    /** GPS fixes used so far (guided walk; 0 for the known-distance walk). */
    val usableFixes: Int,
    /** GPS fixes rejected so far (guided walk). */
    val rejectedFixes: Int,
    /** 1-sigma of the distance scale learned so far, as a fraction (guided walk; null otherwise). */
    val scaleSigma: Double?,
    /** Fraction of the walk that is done, 0..1 (how it is measured: [CalibratePresenter]). */
    val fractionDone: Double,
    /** What the walker should do now (the library's words for the guided walk). */
    val instruction: String,
    /** Further notes from the library (e.g. "many GPS fixes are rejected (45 %)"). */
    val notes: List<String> = emptyList(),
)

/** How a calibration walk ended. */
sealed interface CalibrationOutcome {
    /** The walk was used: the new profile. */
    data class Accepted(val profile: Profile, val summary: String) : CalibrationOutcome

    /** The walk was not used: the reasons, for the walker. */
    data class Refused(
        val reasons: List<String>,
        /** The walk's module (device id), when known: its profile counts the refused walk. */
        val moduleId: String? = null,
    ) : CalibrationOutcome
}
