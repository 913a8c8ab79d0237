// The idiomatic Kotlin layer over the generated bindings (org.plasys.mobile.ffi): suspend
// functions that run the blocking calls on an IO dispatcher, Flows for listener streams
// (callbackFlow), Closeable objects. Plain Kotlin + kotlinx-coroutines: the same source builds
// for the JVM (tests) and Android.
package org.plasys.mobile

import kotlinx.coroutines.CoroutineDispatcher
import kotlinx.coroutines.Dispatchers
import kotlinx.coroutines.channels.Channel
import kotlinx.coroutines.channels.awaitClose
import kotlinx.coroutines.flow.Flow
import kotlinx.coroutines.flow.buffer
import kotlinx.coroutines.flow.callbackFlow
import kotlinx.coroutines.flow.filterIsInstance
import kotlinx.coroutines.flow.map
import kotlinx.coroutines.withContext
import org.plasys.mobile.ffi.CalibrationListener
import org.plasys.mobile.ffi.CalibrationOutcome
import org.plasys.mobile.ffi.CalibrationProgress
import org.plasys.mobile.ffi.CalibrationWalkSession
import org.plasys.mobile.ffi.ExportFormat
import org.plasys.mobile.ffi.ExportOptions
import org.plasys.mobile.ffi.FoundModuleRecord
import org.plasys.mobile.ffi.GpsFixRecord
import org.plasys.mobile.ffi.GpsStatus
import org.plasys.mobile.ffi.LinkEvent
import org.plasys.mobile.ffi.LinkStatusRecord
import org.plasys.mobile.ffi.LivePosition
import org.plasys.mobile.ffi.LiveStep
import org.plasys.mobile.ffi.LiveTrip
import org.plasys.mobile.ffi.LiveTripListener
import org.plasys.mobile.ffi.ModuleSeen
import org.plasys.mobile.ffi.ModuleSource
import org.plasys.mobile.ffi.NavMethod
import org.plasys.mobile.ffi.PairedModule
import org.plasys.mobile.ffi.Plasys
import org.plasys.mobile.ffi.PlasysException
import org.plasys.mobile.ffi.Profile
import org.plasys.mobile.ffi.ScanEnd
import org.plasys.mobile.ffi.ScanListener
import org.plasys.mobile.ffi.TrackSummary
import org.plasys.mobile.ffi.TripDetails
import org.plasys.mobile.ffi.TripListItem
import org.plasys.mobile.ffi.TripSummary
import org.plasys.mobile.ffi.TripTrack
import com.sun.jna.Native
import java.io.Closeable
import java.util.concurrent.atomic.AtomicBoolean

/**
 * Keeps the library thread that is calling back into Kotlin attached to the JVM.
 *
 * The library calls its listeners from its own threads (one per live trip, scan or calibration
 * walk). JNA attaches such a native thread to the JVM for each callback and, unless told
 * otherwise, detaches it again on return; for a listener called several times a second, that
 * attach and detach was most of each call's cost (1-2 ms per call on the JVM here, see
 * docs/mobile.md "Performance"). `Native.detach(false)` keeps the thread attached until it
 * ends, when JNA detaches it. Cheap after the first call on a thread.
 */
private val callbackThreadKept = ThreadLocal.withInitial { false }

private fun keepCallbackThreadAttached() {
    if (!callbackThreadKept.get()) {
        Native.detach(false)
        callbackThreadKept.set(true)
    }
}

/** One result of a streaming scan ([PlasysClient.scanEvents]), as a [Flow] element. */
sealed interface ScanEvent {
    /** A PLASYS module was seen for the first time in this scan. */
    data class Found(val module: ModuleSeen) : ScanEvent

    /** The scan ended (its timeout, or a platform failure in [ScanEnd.failure]); the last element. */
    data class Finished(val end: ScanEnd) : ScanEvent
}

/** One update of a live trip, as a [Flow] element. */
sealed interface LiveEvent {
    /** The trip is recording; control it (GPS, stop) through [control]. Always the first event. */
    data class Started(val control: LiveTripControl) : LiveEvent

    /** A position with its 1-sigma and the running distance (coalesced when the collector is slow). */
    data class Position(val position: LivePosition) : LiveEvent

    /** A body step. */
    data class Step(val step: LiveStep) : LiveEvent

    /** The link changed phase or lost samples. */
    data class Link(val status: LinkStatusRecord) : LiveEvent

    /** A GPS fix pushed by the app, as stored. */
    data class Gps(val fix: GpsFixRecord) : LiveEvent

    /** GPS quality or the fusion state changed. */
    data class GpsState(val status: GpsStatus) : LiveEvent

    /** The trip was stopped and stored; the last event before the flow completes. */
    data class Stopped(val summary: TripSummary) : LiveEvent
}

/**
 * Controls a live trip started by [PlasysClient.liveTrip]. [stop] ends it (and the flow);
 * cancelling the flow's collection stops it too.
 */
class LiveTripControl internal constructor(
    /** The generated object, for calls this layer does not wrap. */
    val trip: LiveTrip,
    private val io: CoroutineDispatcher,
    private val onStopped: (TripSummary) -> Unit,
    private val onStopFailed: (Exception) -> Unit,
) {
    private val stopCalled = AtomicBoolean(false)

    /** The stored trip's id. */
    val tripId: Long get() = trip.tripId()

    /** Seconds since the trip started: the time base of [GpsFixRecord.tS]. */
    val elapsedS: Double get() = trip.elapsedS()

    /** Stores a GPS fix from the phone (never blocks). */
    fun pushGps(fix: GpsFixRecord) = trip.pushGps(fix)

    /**
     * The fused track so far, one position per fused stride, as the fusion now places it
     * (empty while the GPS fusion is not active). Fetch it when [GpsStatus.trackRevision]
     * changes: the positions delivered before the fusion anchored the trip on GPS (or put it
     * back after an outage) have moved.
     */
    fun fusedTrack(): List<LivePosition> = trip.fusedTrack()

    /** Stores a GPS fix measured now. */
    fun pushGpsNow(latDeg: Double, lonDeg: Double, altM: Double, hAccM: Double) =
        trip.pushGpsNow(latDeg, lonDeg, altM, hAccM)

    /** Simulated module only: waits until its walk has been delivered (true) or [timeoutS] passed. */
    suspend fun awaitWalkFinished(timeoutS: Double): Boolean = withContext(io) { trip.waitWalkFinished(timeoutS) }

    /**
     * Stops and stores the trip; the flow then emits [LiveEvent.Stopped] and completes. When
     * the stop fails (e.g. [PlasysException.Unprocessable] for a trip stopped before the
     * foot's still start, or a storage error: the trip is then kept as interrupted), the
     * recording has ended all the same: this throws, and the flow fails with the same
     * exception instead of waiting for a [LiveEvent.Stopped] that will not come.
     */
    suspend fun stop(): TripSummary =
        withContext(io) {
            // Only the first stop ends the flow: a second one (Closed) must not end it before
            // the first one's Stopped is sent.
            val first = stopCalled.compareAndSet(false, true)
            val summary =
                try {
                    trip.stop()
                } catch (e: Exception) {
                    if (first) onStopFailed(e)
                    throw e
                }
            onStopped(summary)
            summary
        }
}

/** One update of a guided calibration walk, as a [Flow] element. */
sealed interface CalibrationEvent {
    /** The walk is recording; finish it through [control]. Always the first event. */
    data class Started(val control: CalibrationWalkControl) : CalibrationEvent

    /** Progress: phase, metres with good GPS, sigmas, messages for the walker. */
    data class Progress(val progress: CalibrationProgress) : CalibrationEvent

    /** The walk ended: the profile was taught, or why the walk does not count. Last event. */
    data class Finished(val outcome: CalibrationOutcome) : CalibrationEvent
}

/** Controls a guided calibration walk started by [PlasysClient.calibrationWalk]. */
class CalibrationWalkControl internal constructor(
    /** The generated object, for calls this layer does not wrap. */
    val session: CalibrationWalkSession,
    private val io: CoroutineDispatcher,
    private val onFinished: (CalibrationOutcome) -> Unit,
    private val onFinishFailed: (Exception) -> Unit,
) {
    private val finishCalled = AtomicBoolean(false)

    /** The walk's trip id. */
    val tripId: Long get() = session.tripId()

    /** Simulated module only: waits until its walk has been delivered (true) or [timeoutS] passed. */
    suspend fun awaitWalkFinished(timeoutS: Double): Boolean = withContext(io) { session.waitWalkFinished(timeoutS) }

    /**
     * Ends the walk (stops its trip); teaches the profile when it counts. The flow then
     * completes. When the finish fails (e.g. [PlasysException.Unprocessable]: the walk's trip
     * could not be navigated), this throws and the flow fails with the same exception, as
     * [LiveTripControl.stop] does.
     */
    suspend fun finish(): CalibrationOutcome =
        withContext(io) {
            val first = finishCalled.compareAndSet(false, true)
            val outcome =
                try {
                    session.finish()
                } catch (e: Exception) {
                    if (first) onFinishFailed(e)
                    throw e
                }
            onFinished(outcome)
            outcome
        }
}

/**
 * The app's handle on PLASYS (one per process, for the app's lifetime). Thread-safe.
 * Close it (or `use { }`) to stop a live trip and release the database; calls after
 * [close] throw [PlasysException.Closed]; closing twice does nothing.
 */
class PlasysClient private constructor(
    /** The generated object, for calls this layer does not wrap. */
    val ffi: Plasys,
    private val io: CoroutineDispatcher,
) : Closeable {
    companion object {
        /** Opens PLASYS on the app's data directory (e.g. `context.filesDir`). */
        suspend fun open(
            dataDir: String,
            io: CoroutineDispatcher = Dispatchers.IO,
        ): PlasysClient = withContext(io) { PlasysClient(Plasys.open(dataDir), io) }

        /** Blocking variant of [open], for code without coroutines (and tests). */
        fun openBlocking(dataDir: String): PlasysClient = PlasysClient(Plasys.open(dataDir), Dispatchers.IO)
    }

    private val closed = AtomicBoolean(false)

    /** Stops a live trip if one is recording, closes the database and frees the native object. */
    override fun close() {
        if (!closed.compareAndSet(false, true)) return
        try {
            ffi.shutdown()
        } finally {
            ffi.close()
        }
    }

    private fun <T> checked(block: () -> T): T {
        if (closed.get()) throw PlasysException.Closed("PLASYS is closed")
        return block()
    }

    // ---- devices

    /** Scans for modules for [timeoutS] seconds, strongest first. */
    suspend fun scan(timeoutS: Double = 5.0): List<FoundModuleRecord> = withContext(io) { checked { ffi.scan(timeoutS) } }

    /**
     * Scans for at most [timeoutS] seconds when collected: [ScanEvent.Found] for each module as
     * soon as it is seen (once per module), then [ScanEvent.Finished] with every module found
     * (strongest first), and completes. Cancelling the collection stops the scan at once.
     * Bluetooth off, a missing permission or no Bluetooth fail the flow with
     * [PlasysException.BluetoothOff], [PlasysException.PermissionDenied],
     * [PlasysException.BluetoothUnavailable] before anything is emitted.
     */
    fun scanEvents(timeoutS: Double = 5.0): Flow<ScanEvent> =
        callbackFlow {
            val listener =
                object : ScanListener {
                    override fun onModuleFound(module: ModuleSeen) {
                        keepCallbackThreadAttached()
                        trySend(ScanEvent.Found(module))
                    }

                    override fun onScanFinished(end: ScanEnd) {
                        trySend(ScanEvent.Finished(end))
                        channel.close()
                    }
                }
            val handle = withContext(io) { checked { ffi.startScan(timeoutS, listener) } }
            awaitClose {
                handle.stop()
                handle.close()
            }
        }.buffer(Channel.UNLIMITED)

    /** The modules of [scanEvents] alone, each as it is found; completes at the scan's end. */
    fun modulesFound(timeoutS: Double = 5.0): Flow<ModuleSeen> =
        scanEvents(timeoutS).filterIsInstance<ScanEvent.Found>().map { it.module }

    /** The paired modules. */
    suspend fun pairedModules(): List<PairedModule> = withContext(io) { checked { ffi.pairedModules() } }

    /** Pairs the module with this id (from [scan]). */
    suspend fun pair(moduleId: String): PairedModule = withContext(io) { checked { ffi.pair(moduleId) } }

    /** Forgets a paired module. */
    suspend fun forget(deviceId: String): Boolean = withContext(io) { checked { ffi.forget(deviceId) } }

    // ---- live trip

    /**
     * Starts a live trip when collected: first [LiveEvent.Started] (with the control to push
     * GPS and stop), then the updates in order, then [LiveEvent.Stopped] after
     * [LiveTripControl.stop]; when the stop fails, the flow fails with the stop's exception.
     * Cancelling the collection stops and stores the trip. A second live trip while one
     * records fails the flow with [PlasysException.AlreadyRecording].
     */
    fun liveTrip(source: ModuleSource): Flow<LiveEvent> =
        callbackFlow {
            // Updates that arrive before Started was sent wait here, so Started is first.
            val lock = Any()
            val early = ArrayList<LiveEvent>()
            var started = false

            fun deliver(ev: LiveEvent) {
                keepCallbackThreadAttached()
                synchronized(lock) {
                    if (started) trySend(ev) else early.add(ev)
                }
            }
            val listener =
                object : LiveTripListener {
                    override fun onPosition(position: LivePosition) = deliver(LiveEvent.Position(position))

                    override fun onStep(step: LiveStep) = deliver(LiveEvent.Step(step))

                    override fun onLinkStatus(status: LinkStatusRecord) = deliver(LiveEvent.Link(status))

                    override fun onGpsFix(fix: GpsFixRecord) = deliver(LiveEvent.Gps(fix))

                    override fun onGpsStatus(status: GpsStatus) = deliver(LiveEvent.GpsState(status))
                }
            val trip = withContext(io) { checked { ffi.startLiveTrip(source, listener) } }
            val control =
                LiveTripControl(
                    trip,
                    io,
                    onStopped = { summary ->
                        trySend(LiveEvent.Stopped(summary))
                        channel.close()
                    },
                    // A stop that failed ends the flow with its error, so collectors do not
                    // wait forever for Stopped.
                    onStopFailed = { e -> channel.close(e) },
                )
            synchronized(lock) {
                trySend(LiveEvent.Started(control))
                early.forEach { trySend(it) }
                early.clear()
                started = true
            }
            awaitClose {
                try {
                    if (trip.isRecording()) trip.stop()
                } catch (e: PlasysException) {
                    // Already stopped elsewhere, or the store failed (kept as interrupted).
                } finally {
                    trip.close()
                }
            }
        }.buffer(Channel.UNLIMITED)

    /** The live trip being recorded, if any (e.g. after the UI was recreated). */
    fun currentLiveTrip(): LiveTrip? = checked { ffi.liveTrip() }

    // ---- history

    /** Trips, newest first (one page). */
    suspend fun listTrips(
        offset: Long = 0,
        limit: Int = 50,
    ): List<TripListItem> = withContext(io) { checked { ffi.listTrips(offset.toULong(), limit.toUInt()) } }

    /** How many trips are stored. */
    suspend fun tripCount(): Long = withContext(io) { checked { ffi.tripCount().toLong() } }

    /** One trip. */
    suspend fun trip(tripId: Long): TripDetails = withContext(io) { checked { ffi.trip(tripId) } }

    /** A trip's track (strides with sigma, lat/lon when placed). */
    suspend fun track(
        tripId: Long,
        options: ExportOptions = ExportOptions(),
    ): TripTrack = withContext(io) { checked { ffi.track(tripId, options) } }

    /** A trip's GPS fixes. */
    suspend fun gpsFixes(tripId: Long): List<GpsFixRecord> = withContext(io) { checked { ffi.gpsFixes(tripId) } }

    /** A trip's link events. */
    suspend fun linkEvents(tripId: Long): List<LinkEvent> = withContext(io) { checked { ffi.linkEvents(tripId) } }

    /** A trip exported as text (GPX, GeoJSON, CSV). */
    suspend fun export(
        tripId: Long,
        format: ExportFormat,
        options: ExportOptions = ExportOptions(),
    ): String = withContext(io) { checked { ffi.exportTrip(tripId, format, options) } }

    /** A trip exported into a file. */
    suspend fun exportToFile(
        tripId: Long,
        format: ExportFormat,
        path: String,
        options: ExportOptions = ExportOptions(),
    ) = withContext(io) { checked { ffi.exportTripToFile(tripId, format, path, options) } }

    /** A trip's track drawn as PNG bytes. */
    suspend fun plotPng(
        tripId: Long,
        trackId: Long? = null,
    ): ByteArray = withContext(io) { checked { ffi.plotPng(tripId, trackId) } }

    /** Deletes a trip. */
    suspend fun delete(tripId: Long) = withContext(io) { checked { ffi.deleteTrip(tripId) } }

    /** Navigates a trip again with [method] (null: its own) and stores the new track. */
    suspend fun reprocess(
        tripId: Long,
        method: NavMethod? = null,
    ): TrackSummary = withContext(io) { checked { ffi.reprocessTrip(tripId, method) } }

    // ---- calibration and profiles

    /**
     * Starts a guided calibration walk when collected: [CalibrationEvent.Started], progress
     * updates, then [CalibrationEvent.Finished] after [CalibrationWalkControl.finish].
     * Cancelling the collection before that ends the walk (its outcome is stored).
     */
    fun calibrationWalk(source: ModuleSource): Flow<CalibrationEvent> =
        callbackFlow {
            val lock = Any()
            val early = ArrayList<CalibrationEvent>()
            var started = false
            val listener =
                object : CalibrationListener {
                    override fun onProgress(progress: CalibrationProgress) {
                        keepCallbackThreadAttached()
                        synchronized(lock) {
                            val ev = CalibrationEvent.Progress(progress)
                            if (started) trySend(ev) else early.add(ev)
                        }
                    }
                }
            val session = withContext(io) { checked { ffi.startCalibrationWalk(source, listener) } }
            val finished = AtomicBoolean(false)
            val control =
                CalibrationWalkControl(
                    session,
                    io,
                    onFinished = { outcome ->
                        finished.set(true)
                        trySend(CalibrationEvent.Finished(outcome))
                        channel.close()
                    },
                    // The walk has ended all the same: the flow fails with the finish's error.
                    onFinishFailed = { e ->
                        finished.set(true)
                        channel.close(e)
                    },
                )
            synchronized(lock) {
                trySend(CalibrationEvent.Started(control))
                early.forEach { trySend(it) }
                early.clear()
                started = true
            }
            awaitClose {
                try {
                    if (!finished.get()) session.finish()
                } catch (e: PlasysException) {
                    // Finished elsewhere, or the store failed.
                } finally {
                    session.close()
                }
            }
        }.buffer(Channel.UNLIMITED)

    /** A module's profile ([module]: its device id; null: the paired module's). */
    suspend fun profile(module: String? = null): Profile = withContext(io) { checked { ffi.profile(module) } }

    /** Forgets what a module's profile learned ([module] as in [profile]). */
    suspend fun resetProfile(module: String? = null): Profile = withContext(io) { checked { ffi.resetProfile(module) } }

    /** A stored trip walked on a track of known length teaches its module's distance scale. */
    suspend fun calibrateKnownDistance(
        tripId: Long,
        trueDistanceM: Double,
        trackSigmaM: Double = 0.1,
    ): Profile = withContext(io) { checked { ffi.calibrateKnownDistance(tripId, trueDistanceM, trackSigmaM) } }
}
