package org.plasys.demo.library

import kotlinx.coroutines.CompletableDeferred
import kotlinx.coroutines.CoroutineScope
import kotlinx.coroutines.Dispatchers
import kotlinx.coroutines.SupervisorJob
import kotlinx.coroutines.channels.Channel
import kotlinx.coroutines.flow.Flow
import kotlinx.coroutines.flow.asFlow
import kotlinx.coroutines.flow.flow
import kotlinx.coroutines.flow.receiveAsFlow
import kotlinx.coroutines.launch
import kotlinx.coroutines.withContext
import org.plasys.demo.state.AppError
import org.plasys.demo.state.CalibrationOutcome
import org.plasys.demo.state.CalibrationProgress
import org.plasys.demo.state.CalibrationWalk
import org.plasys.demo.state.ExportFormat
import org.plasys.demo.state.ExportedTrip
import org.plasys.demo.state.FoundModule
import org.plasys.demo.state.GpsQuality
import org.plasys.demo.state.LinkPhase
import org.plasys.demo.state.LiveEvent
import org.plasys.demo.state.LiveTrip
import org.plasys.demo.state.PairedModule
import org.plasys.demo.state.PhoneFix
import org.plasys.demo.state.PlasysGateway
import org.plasys.demo.state.Profile
import org.plasys.demo.state.TrackPoint
import org.plasys.demo.state.TripDetail
import org.plasys.demo.state.TripRow
import org.plasys.demo.state.TripSource
import org.plasys.demo.state.TripState
import org.plasys.demo.state.TripSummary
import org.plasys.mobile.LiveTripControl
import org.plasys.mobile.PlasysClient
import org.plasys.mobile.ffi.GpsFixRecord
import org.plasys.mobile.ffi.LinkEventKind
import org.plasys.mobile.ffi.ModuleSource
import org.plasys.mobile.ffi.NavMethod
import org.plasys.mobile.ffi.PlasysException
import org.plasys.mobile.ffi.SimulatedFaults
import org.plasys.mobile.ffi.SimulatedWalk
import org.plasys.mobile.ffi.TripStatus
import org.plasys.mobile.LiveEvent as FfiEvent
import org.plasys.mobile.ffi.CalibrationOutcome as FfiOutcome
import org.plasys.mobile.ffi.ExportFormat as FfiFormat
import org.plasys.mobile.ffi.GpsQuality as FfiGpsQuality
import org.plasys.mobile.ffi.LinkPhase as FfiLinkPhase
import org.plasys.mobile.ffi.Profile as FfiProfile

/**
 * [PlasysGateway] over the library's Kotlin bindings (`org.plasys.mobile`: the idiomatic
 * [PlasysClient] over the generated `org.plasys.mobile.ffi`). The one place that knows the
 * binding types: records are converted to the app's values here, and the library's exceptions
 * (one class per variant of its error enum) to [AppError], keeping the library's message.
 */
class LibraryGateway private constructor(private val client: PlasysClient) : PlasysGateway, AutoCloseable {
    /** Where the live trip's flow is collected (it outlives the caller's coroutine). */
    private val scope = CoroutineScope(SupervisorJob() + Dispatchers.IO)

    override fun scan(timeoutS: Double): Flow<FoundModule> = flow {
        // The library's scan returns when it ends; its results are emitted strongest first.
        val found = mapped { client.scan(timeoutS) }
        found.map { FoundModule(it.id, it.name, it.rssiDbm?.toInt()) }.asFlow().collect { emit(it) }
    }

    override suspend fun pair(module: FoundModule): PairedModule = mapped {
        val p = client.pair(module.id)
        PairedModule(p.deviceId, p.name)
    }

    override suspend fun forget() = mapped {
        for (p in client.pairedModules()) client.forget(p.deviceId)
    }

    override suspend fun pairedModule(): PairedModule? = mapped {
        client.pairedModules().firstOrNull()?.let { PairedModule(it.deviceId, it.name) }
    }

    override suspend fun startTrip(source: TripSource): LiveTrip {
        val started = CompletableDeferred<LiveTripControl>()
        val events = Channel<LiveEvent>(Channel.UNLIMITED)
        val stopped = CompletableDeferred<TripSummary>()
        scope.launch {
            try {
                client.liveTrip(moduleSource(source)).collect { e ->
                    when (e) {
                        is FfiEvent.Started -> started.complete(e.control)
                        is FfiEvent.Stopped -> stopped.complete(summary(e.summary))
                        else -> convert(e)?.let { events.send(it) }
                    }
                }
            } catch (e: Exception) {
                val err = appError(e)
                started.completeExceptionally(err)
                stopped.completeExceptionally(err)
            } finally {
                events.close()
            }
        }
        val control = try {
            started.await()
        } catch (e: AppError) {
            throw e
        }
        return object : LiveTrip {
            override val tripId: Long = control.tripId
            override val events: Flow<LiveEvent> = events.receiveAsFlow()

            override fun pushGps(fix: PhoneFix, ageS: Double) {
                // On the trip's time base: now (trip time) minus the fix's age.
                val tS = (control.elapsedS - ageS).coerceAtLeast(0.0)
                try {
                    control.pushGps(GpsFixRecord(tS, fix.latDeg, fix.lonDeg, fix.altM, fix.hAccM))
                } catch (e: PlasysException) {
                    // A fix the library refuses (out of range) or after the stop: not for the user.
                }
            }

            override suspend fun stop(): TripSummary = mapped {
                control.stop()
                stopped.await()
            }
        }
    }

    override suspend fun listTrips(limit: Int, offset: Long): List<TripRow> = mapped {
        client.listTrips(offset, limit).map { row(it) }
    }

    override suspend fun trip(id: Long): TripDetail = mapped { detail(id) }

    override suspend fun export(id: Long, format: ExportFormat): ExportedTrip = mapped {
        val f = when (format) {
            ExportFormat.GPX -> FfiFormat.GPX
            ExportFormat.GEOJSON -> FfiFormat.GEO_JSON
        }
        ExportedTrip("plasys-trip-$id.${format.extension}", format.mimeType, client.export(id, f))
    }

    override suspend fun deleteTrip(id: Long) = mapped { client.delete(id) }

    override suspend fun reprocess(id: Long, method: String): TripDetail = mapped {
        val m = NavMethod.entries.firstOrNull { methodName(it) == method }
            ?: throw AppError.InvalidInput("unknown method \"$method\" (expected one of ${NavMethod.entries.joinToString { methodName(it) }})")
        client.reprocess(id, m)
        detail(id)
    }

    override suspend fun startCalibrationWalk(source: TripSource): CalibrationWalk =
        throw AppError.Other("calibration walks are not in the library's API yet")

    override suspend fun startKnownDistanceWalk(source: TripSource, distanceM: Double): CalibrationWalk =
        throw AppError.Other("calibration walks are not in the library's API yet")

    override suspend fun profile(): Profile = throw AppError.Other("profiles are not in the library's API yet")

    override suspend fun resetProfile(): Profile = throw AppError.Other("profiles are not in the library's API yet")

    /** Stops a live trip if one records and closes the library. */
    override fun close() = client.close()

    private suspend fun detail(id: Long): TripDetail {
        val d = client.trip(id)
        val track = try {
            client.track(id).points.map { TrackPoint(it.tS, it.eastM, it.northM, maxOf(it.sigmaEastM, it.sigmaNorthM)) }
        } catch (e: PlasysException) {
            emptyList() // an interrupted trip never reprocessed has no track
        }
        val events = client.linkEvents(id)
        // The detail shows the newest track (the live one, or the last reprocessing).
        val newest = d.tracks.lastOrNull()
        val base = row(d.trip)
        return TripDetail(
            row = if (newest == null) base else base.copy(
                distanceM = newest.distanceM,
                durationS = newest.durationS,
                steps = newest.steps.toInt(),
                method = newest.method?.let { methodName(it) } ?: base.method,
            ),
            strides = d.tracks.lastOrNull()?.strides?.toInt(),
            gapS = d.trip.gapS,
            lostSamples = events.filter { it.kind == LinkEventKind.GAP }.sumOf { (it.value ?: 0.0).toLong() },
            corruptFrames = events.count { it.kind == LinkEventKind.CRC_ERROR }.toLong(),
            disconnects = events.count { it.kind == LinkEventKind.DISCONNECT },
            gpsFixes = d.gpsFixes.toLong(),
            track = track,
            methods = NavMethod.entries.map { methodName(it) },
        )
    }

    private fun moduleSource(s: TripSource): ModuleSource = when (s) {
        TripSource.PairedModule -> ModuleSource.Paired(PAIRED_SCAN_S)
        is TripSource.Simulated -> ModuleSource.Simulated(
            SimulatedWalk(
                distanceM = s.distanceM,
                seed = s.seed.toULong(),
                pace = s.pace,
                feedGps = true,
                faults = SimulatedFaults(s.lossPct, s.disconnectAtS, s.disconnectForS),
            ),
        )
    }

    private fun convert(e: FfiEvent): LiveEvent? = when (e) {
        is FfiEvent.Position -> LiveEvent.Position(
            e.position.tS, e.position.eastM, e.position.northM,
            maxOf(e.position.sigmaEastM, e.position.sigmaNorthM), e.position.distanceM,
        )
        is FfiEvent.Step -> LiveEvent.Step(e.step.tS, e.step.steps.toInt())
        is FfiEvent.Link -> LiveEvent.Link(
            phase = when (val p = e.status.phase) {
                FfiLinkPhase.Connecting -> LinkPhase.Connecting
                is FfiLinkPhase.Streaming -> LinkPhase.Streaming(p.name)
                is FfiLinkPhase.Reconnecting -> LinkPhase.Reconnecting(p.attempt.toInt(), p.reason)
                is FfiLinkPhase.Lost -> LinkPhase.Lost(p.reason)
            },
            lostSamples = e.status.lostSamples.toLong(),
            corruptFrames = e.status.corruptFrames.toLong(),
            gapS = e.status.gapS,
        )
        is FfiEvent.GpsState -> LiveEvent.Gps(
            quality = when (e.status.quality) {
                FfiGpsQuality.NO_FIX -> GpsQuality.NONE
                FfiGpsQuality.POOR -> GpsQuality.POOR
                FfiGpsQuality.GOOD -> GpsQuality.GOOD
            },
            hAccM = e.status.lastHAccM,
            usedByFusion = e.status.fusion is org.plasys.mobile.ffi.FusionState.Fusing,
        )
        is FfiEvent.Gps, is FfiEvent.Started, is FfiEvent.Stopped -> null
    }

    companion object {
        /** How long a start on the paired module looks for it, s. */
        const val PAIRED_SCAN_S = 10.0

        /** Opens the library on the app's data directory (blocking: opens the database). */
        fun open(dataDir: String): LibraryGateway = try {
            LibraryGateway(PlasysClient.openBlocking(dataDir))
        } catch (e: Exception) {
            throw appError(e)
        }

        /** The CLI's name of a method ("ekf-smoothed"), which the history shows and offers. */
        fun methodName(m: NavMethod): String = m.name.lowercase().replace('_', '-')

        private fun row(t: org.plasys.mobile.ffi.TripListItem) = TripRow(
            id = t.tripId,
            state = when (t.status) {
                TripStatus.RECORDING -> TripState.RECORDING
                TripStatus.FINISHED -> TripState.FINISHED
                TripStatus.INTERRUPTED -> TripState.INTERRUPTED
            },
            startedAtUnixS = t.startedAtUnixS,
            distanceM = t.distanceM,
            durationS = t.durationS,
            steps = t.steps?.toInt(),
            method = t.method?.let { methodName(it) } ?: "unknown",
        )

        private fun summary(s: org.plasys.mobile.ffi.TripSummary) = TripSummary(
            tripId = s.tripId,
            distanceM = s.nav.distanceM,
            steps = s.nav.steps.toInt(),
            strides = s.nav.strides.toInt(),
            durationS = s.durationS,
            lostSamples = s.link.lostSamples.toLong(),
            disconnects = s.link.disconnects.toInt(),
            gapS = s.nav.gapS,
        )

        /** The library's profile: the scale as a multiplier (true = scale x measured), per band in the details. */
        private fun profile(p: FfiProfile): Profile {
            val main = p.scales.firstOrNull { it.band == "normal" } ?: p.scales.firstOrNull()
            return Profile(
                distanceScale = 1.0 + (main?.scale ?: 0.0),
                walks = p.walks.toInt(),
                details = p.scales.map {
                    "Distance scale at a ${it.band} pace: ${"%.3f".format(1.0 + it.scale)} ± ${"%.3f".format(it.sigma)}"
                } + "Heading drift: ${"%.2f".format(Math.toDegrees(p.driftRadS) * 3600.0)} ± " +
                    "${"%.2f".format(Math.toDegrees(p.driftSigmaRadS) * 3600.0)} °/h, from ${"%.0f".format(p.metres)} m walked",
            )
        }

        @Suppress("unused")
        private fun outcome(o: FfiOutcome): CalibrationOutcome = when (o) {
            is FfiOutcome.Calibrated -> CalibrationOutcome.Accepted(profile(o.profile), "Trip ${o.tripId} calibrated your stride.")
            is FfiOutcome.Refused -> CalibrationOutcome.Refused(listOf(o.reason))
        }

        /** The library's exception as the app's error (the message is the library's, for people). */
        fun appError(e: Throwable): AppError {
            val m = e.message ?: e.toString()
            return when (e) {
                is AppError -> e
                is PlasysException.BluetoothOff -> AppError.BluetoothOff(m)
                is PlasysException.BluetoothUnavailable -> AppError.BluetoothUnavailable(m)
                is PlasysException.PermissionDenied -> AppError.PermissionDenied(m)
                is PlasysException.ModuleNotFound, is PlasysException.PairedModuleNotFound -> AppError.ModuleNotFound(m)
                is PlasysException.WrongDevice -> AppError.WrongDevice(m)
                is PlasysException.NotPaired -> AppError.NotPaired(m)
                is PlasysException.AlreadyRecording -> AppError.AlreadyRecording(m, null)
                is PlasysException.TripNotFound -> AppError.TripNotFound(m, null)
                is PlasysException.DatabaseBusy -> AppError.DatabaseBusy(m)
                is PlasysException.DatabaseDamaged, is PlasysException.NewerSchema, is PlasysException.NotAPlasysDatabase ->
                    AppError.DatabaseUnusable(m)
                is PlasysException.InvalidInput -> AppError.InvalidInput(m)
                is PlasysException.Io -> AppError.Io(m)
                else -> AppError.Other(m)
            }
        }

        private suspend fun <T> mapped(block: suspend () -> T): T = try {
            withContext(Dispatchers.IO) { block() }
        } catch (e: kotlinx.coroutines.CancellationException) {
            throw e
        } catch (e: Exception) {
            throw appError(e)
        }
    }
}
