package org.plasys.demo.state

import kotlinx.coroutines.flow.Flow

/**
 * What the screens need from the PLASYS library, in the app's terms. [LibraryGateway]
 * implements it over the library's Kotlin bindings (the real Rust library through JNA), and the
 * JVM tests use that same implementation with the simulated module. Every function may be
 * called from any thread; the suspending ones do their blocking work off the caller's thread.
 * Failures arrive as [AppError].
 */
interface PlasysGateway {
    /** Scans for PLASYS modules for [timeoutS] seconds, emitting each module as it is found. */
    fun scan(timeoutS: Double): Flow<FoundModule>

    /** Remembers [module] as the paired module (replacing any other). */
    suspend fun pair(module: FoundModule): PairedModule

    /** Forgets the paired module. */
    suspend fun forget()

    /** The paired module, if any. */
    suspend fun pairedModule(): PairedModule?

    /**
     * Starts recording a trip from [source]. Fails with [AppError.AlreadyRecording] when a trip
     * is being recorded, [AppError.NotPaired] / [AppError.BluetoothOff] / ... for the module.
     */
    suspend fun startTrip(source: TripSource): LiveTrip

    /** Trips, newest first. */
    suspend fun listTrips(limit: Int, offset: Long): List<TripRow>

    /** One trip with its newest track. */
    suspend fun trip(id: Long): TripDetail

    /** The trip exported as text. */
    suspend fun export(id: Long, format: ExportFormat): ExportedTrip

    /** Deletes the trip and everything recorded with it. */
    suspend fun deleteTrip(id: Long)

    /** Navigates the trip's stored frames again with [method] (the current profile applies). */
    suspend fun reprocess(id: Long, method: String): TripDetail

    /** Starts a guided (GPS-aided) calibration walk from [source]. */
    suspend fun startCalibrationWalk(source: TripSource): CalibrationWalk

    /** Starts a known-distance calibration walk of [distanceM] metres from [source]. */
    suspend fun startKnownDistanceWalk(source: TripSource, distanceM: Double): CalibrationWalk

    /**
     * The profile of module [moduleId] (its device id; null: the paired module's, or the
     * user's earlier "default" one when none is paired). A module without a profile of its
     * own shows the one it would start from ([Profile.inherited]).
     */
    suspend fun profile(moduleId: String?): Profile

    /** Resets module [moduleId]'s profile to the defaults (the walks stay in the database). */
    suspend fun resetProfile(moduleId: String?): Profile
}

/** A trip being recorded. */
interface LiveTrip {
    /** The trip's database id. */
    val tripId: Long

    /** The trip's updates, in order (positions may be coalesced when the collector is slow). */
    val events: Flow<LiveEvent>

    /**
     * Hands a phone GPS fix to the trip. [ageS] is how old the fix is now (phone monotonic
     * clock), so the library places it on the trip's time base without the two clocks having
     * to agree. Never blocks.
     */
    fun pushGps(fix: PhoneFix, ageS: Double)

    /** Stops recording and finishes the trip (blocking work runs off the caller's thread). */
    suspend fun stop(): TripSummary

    /**
     * Simulated module only: waits at most [timeoutS] for the simulated walk to have been
     * delivered (true); false at once for a real module.
     */
    suspend fun awaitSimulatedWalkEnd(timeoutS: Double): Boolean
}

/** A calibration walk being recorded. */
interface CalibrationWalk {
    /** Progress updates, in order. */
    val progress: Flow<CalibrationProgress>

    /** Hands a phone GPS fix to the walk (see [LiveTrip.pushGps]). */
    fun pushGps(fix: PhoneFix, ageS: Double)

    /** Ends the walk: the new profile or the reasons it was not used. */
    suspend fun finish(): CalibrationOutcome

    /** Abandons the walk (nothing is learned). */
    suspend fun cancel()

    /** As [LiveTrip.awaitSimulatedWalkEnd]: the demo walk is over, the walker would stop. */
    suspend fun awaitSimulatedWalkEnd(timeoutS: Double): Boolean
}

/** The phone's monotonic clock (`SystemClock.elapsedRealtimeNanos()` on Android). */
fun interface MonotonicClock {
    /** Nanoseconds since boot. */
    fun elapsedRealtimeNanos(): Long
}

/** What the app remembers between runs (SharedPreferences on Android, a map in tests). */
interface Settings {
    /** Whether the app runs on the simulated module. */
    var demoMode: Boolean

    /** The simulated (demo) module's device id, once a demo calibration named it. */
    var demoModuleId: String?
}

/** Settings held in memory (tests, and a first run before anything is stored). */
class InMemorySettings(
    override var demoMode: Boolean = false,
    override var demoModuleId: String? = null,
) : Settings
