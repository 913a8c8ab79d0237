package org.plasys.demo.library

import kotlinx.coroutines.CompletableDeferred
import kotlinx.coroutines.CoroutineScope
import kotlinx.coroutines.Dispatchers
import kotlinx.coroutines.SupervisorJob
import kotlinx.coroutines.channels.Channel
import kotlinx.coroutines.flow.Flow
import kotlinx.coroutines.flow.flow
import kotlinx.coroutines.flow.receiveAsFlow
import kotlinx.coroutines.launch
import kotlinx.coroutines.withContext
import org.plasys.demo.state.AppError
import org.plasys.demo.state.CalibrationOutcome
import org.plasys.demo.state.CalibrationPhase
import org.plasys.demo.state.CalibrationProgress
import org.plasys.demo.state.CalibrationWalk
import org.plasys.demo.state.ExportFormat
import org.plasys.demo.state.ExportedTrip
import org.plasys.demo.state.Format
import org.plasys.demo.state.FoundModule
import org.plasys.demo.state.FusionPhase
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
import org.plasys.mobile.ScanEvent
import org.plasys.mobile.ffi.CalibrationListener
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
import org.plasys.mobile.ffi.CalibrationPhase as FfiPhase
import org.plasys.mobile.ffi.CalibrationProgress as FfiProgress
import org.plasys.mobile.ffi.ExportFormat as FfiFormat
import org.plasys.mobile.ffi.GpsQuality as FfiGpsQuality
import org.plasys.mobile.ffi.LinkPhase as FfiLinkPhase
import org.plasys.mobile.ffi.Profile as FfiProfile
import java.util.concurrent.atomic.AtomicBoolean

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
        // The library's streaming scan: each module as soon as it is seen, then, at the end,
        // every module again with its latest name and signal (the screen replaces by id).
        try {
            client.scanEvents(timeoutS).collect { e ->
                when (e) {
                    is ScanEvent.Found -> emit(FoundModule(e.module.id, e.module.name, e.module.rssiDbm?.toInt()))
                    is ScanEvent.Finished -> {
                        e.end.modules.forEach { emit(FoundModule(it.id, it.name, it.rssiDbm?.toInt())) }
                        // The platform failed during the scan: what was found stays listed.
                        e.end.failure?.let { throw AppError.BluetoothUnavailable(sentence(it)) }
                    }
                }
            }
        } catch (e: kotlinx.coroutines.CancellationException) {
            throw e
        } catch (e: Exception) {
            throw appError(e)
        }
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
            var control: LiveTripControl? = null
            var revision = 0L
            try {
                client.liveTrip(moduleSource(source)).collect { e ->
                    when (e) {
                        is FfiEvent.Started -> {
                            control = e.control
                            started.complete(e.control)
                        }
                        is FfiEvent.Stopped -> stopped.complete(summary(e.summary))
                        else -> convert(e)?.let { events.send(it) }
                    }
                    // The fusion moved positions it had delivered: the path is redrawn from its track.
                    val rev = (e as? FfiEvent.GpsState)?.status?.trackRevision?.toLong() ?: return@collect
                    val c = control ?: return@collect
                    if (rev > revision) {
                        revision = rev
                        val points = c.fusedTrack().map { TrackPoint(it.tS, it.eastM, it.northM, maxOf(it.sigmaEastM, it.sigmaNorthM)) }
                        events.send(LiveEvent.TrackRevised(rev, points))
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
                    control.pushGps(fix.record(tS))
                } catch (e: PlasysException) {
                    // A fix the library refuses (out of range) or after the stop: not for the user.
                }
            }

            override suspend fun stop(): TripSummary = mapped {
                control.stop()
                stopped.await()
            }

            override suspend fun awaitSimulatedWalkEnd(timeoutS: Double): Boolean = mapped {
                control.awaitWalkFinished(timeoutS)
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

    override suspend fun startCalibrationWalk(source: TripSource): CalibrationWalk {
        val updates = Channel<CalibrationProgress>(Channel.UNLIMITED)
        val listener = object : CalibrationListener {
            // Called from the library's thread: hand over and return at once.
            override fun onProgress(progress: FfiProgress) {
                updates.trySend(guidedProgress(progress))
            }
        }
        val session = mapped { client.ffi.startCalibrationWalk(moduleSource(source), listener) }
        val trip = session.trip()
        val ended = AtomicBoolean(false)
        fun end() {
            if (ended.compareAndSet(false, true)) {
                updates.close()
                trip.close()
                session.close()
            }
        }
        return object : CalibrationWalk {
            override val progress: Flow<CalibrationProgress> = updates.receiveAsFlow()

            override fun pushGps(fix: PhoneFix, ageS: Double) {
                if (ended.get()) return
                try {
                    val tS = (trip.elapsedS() - ageS).coerceAtLeast(0.0)
                    trip.pushGps(fix.record(tS))
                } catch (e: PlasysException) {
                    // A fix the library refuses (out of range) or after the end: not for the user.
                }
            }

            override suspend fun finish(): CalibrationOutcome = mapped {
                try {
                    when (val o = session.finish()) {
                        is FfiOutcome.Refused -> CalibrationOutcome.Refused(
                            listOf(sentence(o.reason)),
                            moduleId = runCatching { client.trip(o.tripId).trip.deviceId }.getOrNull(),
                        )
                        else -> outcome(o)
                    }
                } catch (e: PlasysException.Unprocessable) {
                    // The walk's trip could not be navigated (kept as interrupted): it teaches nothing.
                    CalibrationOutcome.Refused(listOf(sentence("the walk could not be measured: ${e.message}")))
                } finally {
                    end()
                }
            }

            override suspend fun awaitSimulatedWalkEnd(timeoutS: Double): Boolean = mapped {
                !ended.get() && session.waitWalkFinished(timeoutS)
            }

            override suspend fun cancel() = mapped {
                try {
                    trip.stop() // the trip is kept; the walk is never finished, so nothing is learned
                } catch (e: PlasysException) {
                    // Already stopped, or too short to navigate: nothing to keep either way.
                } finally {
                    end()
                }
                Unit
            }
        }
    }

    override suspend fun startKnownDistanceWalk(source: TripSource, distanceM: Double): CalibrationWalk {
        val live = startTrip(source)
        return object : CalibrationWalk {
            override val progress: Flow<CalibrationProgress> = flow {
                var steps = 0
                var tS = 0.0
                var walkedM = 0.0
                live.events.collect { e ->
                    when (e) {
                        is LiveEvent.Position -> {
                            tS = maxOf(tS, e.tS)
                            walkedM = e.distanceM
                        }
                        is LiveEvent.Step -> {
                            tS = maxOf(tS, e.tS)
                            steps = e.steps
                        }
                        else -> return@collect
                    }
                    emit(knownDistanceProgress(distanceM, tS, walkedM, steps))
                }
            }

            override fun pushGps(fix: PhoneFix, ageS: Double) = live.pushGps(fix, ageS)

            override suspend fun awaitSimulatedWalkEnd(timeoutS: Double): Boolean = live.awaitSimulatedWalkEnd(timeoutS)

            override suspend fun finish(): CalibrationOutcome {
                val summary = try {
                    live.stop()
                } catch (e: AppError.Unprocessable) {
                    return CalibrationOutcome.Refused(listOf(sentence("the walk could not be measured: ${e.message}")))
                }
                return try {
                    val p = mapped { client.calibrateKnownDistance(summary.tripId, distanceM, KNOWN_TRACK_SIGMA_M) }
                    val profile = profile(p)
                    CalibrationOutcome.Accepted(
                        profile,
                        "Trip ${summary.tripId}: ${Format.metres(summary.distanceM)} measured on a " +
                            "${Format.metres(distanceM)} walk taught your profile.",
                    )
                } catch (e: AppError.InvalidInput) {
                    // The library says why the walk does not fit (too few steps, not the known distance...).
                    CalibrationOutcome.Refused(listOf(sentence(e.message)))
                }
            }

            override suspend fun cancel() {
                try {
                    live.stop() // kept as a trip; no calibration is stored
                } catch (e: AppError) {
                    // Too short to navigate: kept as interrupted.
                }
            }
        }
    }

    override suspend fun profile(moduleId: String?): Profile = mapped { profile(client.profile(moduleId)) }

    override suspend fun resetProfile(moduleId: String?): Profile = mapped { profile(client.resetProfile(moduleId)) }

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
                feedGps = s.feedGps,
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
            fusion = when (e.status.fusion) {
                org.plasys.mobile.ffi.FusionState.Off -> FusionPhase.OFF
                org.plasys.mobile.ffi.FusionState.Waiting -> FusionPhase.WAITING
                is org.plasys.mobile.ffi.FusionState.Fusing -> FusionPhase.FUSING
                is org.plasys.mobile.ffi.FusionState.Coasting -> FusionPhase.COASTING
            },
            accepted = e.status.accepted.toInt(),
            rejected = e.status.rejected.toInt(),
            profileApplied = e.status.profileApplied,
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

        /**
         * How well the end of a known-distance walk is known, 1 sigma, m: where the walker stops
         * against the end mark (about half a step); a measured track itself is known better.
         */
        const val KNOWN_TRACK_SIGMA_M = 0.3

        /**
         * The guided walk's targets, as the library's default calibration sets them
         * (`core::learn::CalibrationConfig::default()`): metres with good GPS, and the distance
         * scale's 1 sigma. They only scale the progress bar; the library decides when it is done.
         */
        const val GUIDED_MIN_GPS_M = 200.0
        const val GUIDED_TARGET_SCALE_SIGMA = 0.003

        /** The known-distance walk counts as walked (the walker may stop) from this fraction on. */
        const val KNOWN_DONE_FRACTION = 0.95

        /** The library's profile: the scale as a multiplier (true = scale x measured), per band in the details. */
        private fun profile(p: FfiProfile): Profile {
            val main = p.scales.firstOrNull { it.band == "normal" } ?: p.scales.firstOrNull()
            val details = if (!p.calibrated) {
                emptyList() // the screen says "not calibrated"
            } else {
                p.scales.map {
                    "Distance scale at a ${it.band} pace: ${"%.3f".format(1.0 + it.scale)} ± ${"%.3f".format(it.sigma)}"
                } + listOf(
                    "Heading drift: ${"%.2f".format(Math.toDegrees(p.driftRadS) * 3600.0)} ± " +
                        "${"%.2f".format(Math.toDegrees(p.driftSigmaRadS) * 3600.0)} °/h",
                    "Turn gain: ${"%+.2f".format(100.0 * p.turnGain)} ± ${"%.2f".format(100.0 * p.turnGainSigma)} % of each turn",
                )
            }
            return Profile(
                moduleId = p.module,
                calibrated = p.calibrated,
                inherited = p.inherited,
                distanceScale = 1.0 + (main?.scale ?: 0.0),
                walks = p.walks.toInt(),
                metresWalked = p.metres,
                walksRefused = p.walksRefused.toInt(),
                details = details + if (p.walksRefused > 0u) listOf("${p.walksRefused} GPS walk(s) did not count.") else emptyList(),
            )
        }

        private fun outcome(o: FfiOutcome): CalibrationOutcome = when (o) {
            is FfiOutcome.Calibrated -> CalibrationOutcome.Accepted(
                profile(o.profile),
                "Trip ${o.tripId} taught your profile (${o.profile.walks} walk(s), ${Format.metres(o.profile.metres)} in all).",
            )
            is FfiOutcome.Refused -> CalibrationOutcome.Refused(listOf(sentence(o.reason)))
        }

        /** A library message as a sentence for the screen (the library writes them in lower case). */
        fun sentence(m: String): String {
            val t = m.trim()
            if (t.isEmpty()) return t
            val first = t.first().uppercaseChar() + t.substring(1)
            return if (first.last() in ".!?") first else "$first."
        }

        /** A guided walk's progress as the screen shows it. */
        fun guidedProgress(p: FfiProgress): CalibrationProgress {
            val phase = when (p.phase) {
                FfiPhase.CHECKING_GPS -> CalibrationPhase.CHECKING_GPS
                FfiPhase.WALKING -> CalibrationPhase.WALKING
                FfiPhase.CONVERGED -> CalibrationPhase.DONE
            }
            // The lesser of the two things the library waits for; 100 % only when it says so.
            val byDistance = p.gpsDistanceM / GUIDED_MIN_GPS_M
            val bySigma = if (p.scaleSigma > 0.0) GUIDED_TARGET_SCALE_SIGMA / p.scaleSigma else 0.0
            val fraction = if (phase == CalibrationPhase.DONE) 1.0 else minOf(byDistance, bySigma).coerceIn(0.0, 0.99)
            val messages = p.messages.map { sentence(it) }
            val instruction = messages.firstOrNull() ?: when (phase) {
                CalibrationPhase.CHECKING_GPS -> "Stand still in the open until GPS is good."
                CalibrationPhase.WALKING -> "Keep walking."
                CalibrationPhase.DONE -> "Done: you can stop."
            }
            return CalibrationProgress(
                phase = phase,
                tS = p.elapsedS,
                distanceM = p.gpsDistanceM,
                usableFixes = p.gpsUsed.toInt(),
                rejectedFixes = p.gpsRejected.toInt(),
                scaleSigma = p.scaleSigma,
                fractionDone = fraction,
                instruction = instruction,
                notes = messages.drop(1),
            )
        }

        /** A known-distance walk's progress: [walkedM] of [targetM] walked, in [steps] steps. */
        fun knownDistanceProgress(targetM: Double, tS: Double, walkedM: Double, steps: Int): CalibrationProgress {
            val fraction = (walkedM / targetM).coerceIn(0.0, 1.0)
            val done = fraction >= KNOWN_DONE_FRACTION
            val instruction = when {
                steps == 0 -> "Stand still at the start mark for two seconds, then walk to the end mark."
                done -> "Stop at the end mark, then press Finish."
                else -> "Keep walking: about ${Format.metres(targetM - walkedM)} to the end mark."
            }
            return CalibrationProgress(
                phase = if (done) CalibrationPhase.DONE else CalibrationPhase.WALKING,
                tS = tS,
                distanceM = walkedM,
                usableFixes = 0,
                rejectedFixes = 0,
                scaleSigma = null,
                fractionDone = fraction,
                instruction = instruction,
            )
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
                is PlasysException.Unprocessable -> AppError.Unprocessable(m)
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

/** The phone's fix as the library's record at trip time [tS], with its Doppler velocity. */
internal fun PhoneFix.record(tS: Double): GpsFixRecord =
    GpsFixRecord(
        tS,
        latDeg,
        lonDeg,
        altM,
        hAccM,
        speedMps = speedMps,
        speedAccMps = speedAccMps,
        bearingDeg = bearingDeg,
        bearingAccDeg = bearingAccDeg,
    )
