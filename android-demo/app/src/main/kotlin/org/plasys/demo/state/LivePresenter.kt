package org.plasys.demo.state

import kotlinx.coroutines.CoroutineScope
import kotlinx.coroutines.Job
import kotlinx.coroutines.flow.MutableStateFlow
import kotlinx.coroutines.flow.StateFlow
import kotlinx.coroutines.flow.asStateFlow
import kotlinx.coroutines.launch
import kotlin.math.hypot

/** The link as the live screen shows it: the phase in words (never colour alone) and the counters. */
data class LinkView(
    val phase: LinkPhase = LinkPhase.Connecting,
    /** Samples known lost so far. */
    val lostSamples: Long = 0,
    /** Corrupt frames so far. */
    val corruptFrames: Long = 0,
    /** Time without samples so far, s. */
    val gapS: Double = 0.0,
    /** Times the link dropped and reconnection began. */
    val drops: Int = 0,
) {
    /** The phase as the screen words it. */
    val label: String
        get() = when (val p = phase) {
            LinkPhase.Connecting -> "Connecting"
            is LinkPhase.Streaming -> "Streaming"
            is LinkPhase.Reconnecting -> "Reconnecting (attempt ${p.attempt})"
            is LinkPhase.Lost -> "Link lost"
        }
}

/** GPS as the live screen shows it. */
data class GpsView(
    val quality: GpsQuality = GpsQuality.NONE,
    /** Accuracy of the last fix the library judged, m. */
    val hAccM: Double? = null,
    /** Whether the fusion uses GPS now. */
    val usedByFusion: Boolean = false,
    /** Phone fixes handed to the trip so far. */
    val phoneFixes: Int = 0,
    /** What the fusion is doing. */
    val fusion: FusionPhase = FusionPhase.OFF,
    /** Fixes the fusion accepted / rejected so far. */
    val accepted: Int = 0,
    val rejected: Int = 0,
    /** Whether the module's learned profile corrects this trip. */
    val profileApplied: Boolean = false,
) {
    /** Quality and fusion state in words. */
    val label: String
        get() {
            val q = when (quality) {
                GpsQuality.NONE -> "no GPS fix"
                GpsQuality.POOR -> "GPS poor"
                GpsQuality.GOOD -> "GPS good"
            }
            val acc = hAccM?.let { " (±${Format.metres(it)})" } ?: ""
            val used = if (usedByFusion) ", used by navigation" else ", not used by navigation"
            val counts = if (accepted + rejected > 0) " ($accepted fixes accepted, $rejected rejected)" else ""
            val profile = if (profileApplied) "; your calibration profile is applied" else ""
            return q + acc + used + " · " + fusion.label + counts + profile
        }
}

/** Everything the live screen shows while a trip records. */
data class LiveTripView(
    val tripId: Long,
    val demo: Boolean,
    /** Trip time of the newest update, s. */
    val durationS: Double = 0.0,
    /** The library's running distance, m (the number stored at stop). */
    val distanceM: Double = 0.0,
    val steps: Int = 0,
    /** The path so far (thinned to [LivePresenter.PATH_MIN_STEP_M]), with 1-sigma. */
    val path: List<TrackPoint> = emptyList(),
    /** Horizontal 1-sigma of the newest position, m. */
    val sigmaM: Double = 0.0,
    val link: LinkView = LinkView(),
    val gps: GpsView = GpsView(),
    /** The fusion's track revision the path is drawn from (see [LiveEvent.TrackRevised]). */
    val trackRevision: Long = 0,
) {
    /** Pace, s per km (null until [LivePresenter.PACE_MIN_DISTANCE_M] is walked). */
    val paceSPerKm: Double?
        get() = if (distanceM >= LivePresenter.PACE_MIN_DISTANCE_M) durationS / (distanceM / 1000.0) else null

    /** This view with [event] applied (pure: the presenter's reducer). */
    fun apply(event: LiveEvent): LiveTripView = when (event) {
        is LiveEvent.Position -> copy(
            durationS = maxOf(durationS, event.tS),
            distanceM = event.distanceM,
            sigmaM = event.sigmaM,
            path = appendThinned(path, TrackPoint(event.tS, event.eastM, event.northM, event.sigmaM)),
        )
        is LiveEvent.Step -> copy(durationS = maxOf(durationS, event.tS), steps = event.steps)
        is LiveEvent.Link -> copy(
            link = LinkView(
                phase = event.phase,
                lostSamples = event.lostSamples,
                corruptFrames = event.corruptFrames,
                gapS = event.gapS,
                drops = link.drops +
                    if (event.phase is LinkPhase.Reconnecting && link.phase !is LinkPhase.Reconnecting) 1 else 0,
            ),
        )
        is LiveEvent.Gps -> copy(
            gps = gps.copy(
                quality = event.quality,
                hAccM = event.hAccM,
                usedByFusion = event.usedByFusion,
                fusion = event.fusion,
                accepted = event.accepted,
                rejected = event.rejected,
                profileApplied = event.profileApplied,
            ),
        )
        is LiveEvent.TrackRevised ->
            if (event.revision <= trackRevision || event.points.isEmpty()) {
                this
            } else {
                // The revised track up to its last stride, then what was drawn after it.
                val end = event.points.last().tS
                val revised = event.points.fold(emptyList<TrackPoint>()) { acc, p -> appendThinned(acc, p) }
                copy(
                    trackRevision = event.revision,
                    path = path.filter { it.tS > end }.fold(revised) { acc, p -> appendThinned(acc, p) },
                )
            }
    }

    private fun appendThinned(path: List<TrackPoint>, p: TrackPoint): List<TrackPoint> {
        val last = path.lastOrNull()
        if (last != null && hypot(p.eastM - last.eastM, p.northM - last.northM) < LivePresenter.PATH_MIN_STEP_M) {
            return path.dropLast(1) + last.copy(sigmaM = p.sigmaM) // keep the newest uncertainty
        }
        val grown = path + p
        if (grown.size <= LivePresenter.PATH_MAX_POINTS) return grown
        // Halve the density, keeping the first and newest points: the drawing stays bounded on long trips.
        return grown.filterIndexed { i, _ -> i % 2 == 0 || i == grown.lastIndex }
    }
}

/** The live screen's phase. */
sealed interface LiveState {
    /** No trip: the start button (on the paired module, or the simulated one in demo mode). */
    data class Idle(val demo: Boolean) : LiveState

    /** Connecting to the module and opening the trip. */
    data class Starting(val demo: Boolean) : LiveState

    /** Recording. */
    data class Recording(val trip: LiveTripView) : LiveState

    /** Stop pressed: the trip is being finished (the last view stays on screen). */
    data class Stopping(val trip: LiveTripView) : LiveState

    /** The trip is stored. */
    data class Finished(val summary: TripSummary, val last: LiveTripView) : LiveState

    /** Starting or stopping failed; [error]'s action says the way forward. */
    data class Failed(val error: AppError, val last: LiveTripView?) : LiveState
}

/**
 * The live trip: start -> updates -> stop, the state the live screen and the recording
 * notification show. Held by the app (not an Activity), so a trip survives the screen turning
 * off and the Activity being recreated; the foreground service drives it.
 */
class LivePresenter(
    private val gateway: PlasysGateway,
    private val settings: Settings,
    private val clock: MonotonicClock,
    private val scope: CoroutineScope,
    /** The simulated walk used in demo mode. */
    private val demoSource: TripSource.Simulated = TripSource.Simulated(),
) {
    private val _state = MutableStateFlow<LiveState>(LiveState.Idle(settings.demoMode))

    /** The current phase. */
    val state: StateFlow<LiveState> = _state.asStateFlow()

    private var trip: LiveTrip? = null
    private var collector: Job? = null

    /** Whether a trip is starting, recording or stopping. */
    val isActive: Boolean
        get() = _state.value.let { it is LiveState.Starting || it is LiveState.Recording || it is LiveState.Stopping }

    /** Starts a trip (ignored while one is active). Returns the job that opens it. */
    fun start(): Job? {
        if (isActive) return null
        val demo = settings.demoMode
        _state.value = LiveState.Starting(demo)
        return scope.launch {
            val opened = catching { gateway.startTrip(if (demo) demoSource else TripSource.PairedModule) }
            val live = opened.getOrElse {
                _state.value = LiveState.Failed(opened.appError() ?: AppError.Other(it.toString()), null)
                return@launch
            }
            trip = live
            _state.value = LiveState.Recording(LiveTripView(tripId = live.tripId, demo = demo))
            collector = scope.launch {
                live.events.collect { event ->
                    when (val s = _state.value) {
                        is LiveState.Recording -> _state.value = LiveState.Recording(s.trip.apply(event))
                        is LiveState.Stopping -> _state.value = LiveState.Stopping(s.trip.apply(event))
                        else -> Unit
                    }
                }
            }
        }
    }

    /** Stops and stores the trip. Returns the job that finishes it (null when nothing records). */
    fun stop(): Job? {
        val s = _state.value as? LiveState.Recording ?: return null
        val live = trip ?: return null
        _state.value = LiveState.Stopping(s.trip)
        return scope.launch {
            val result = catching { live.stop() }
            // The events end when the trip is finished: the last ones are shown. A failed stop
            // ends them too (the library's flow fails with the stop's error), but nothing more
            // is to be shown then, so the collection is not waited for.
            if (result.isFailure) collector?.cancel()
            collector?.join()
            collector = null
            trip = null
            val last = (_state.value as? LiveState.Stopping)?.trip ?: s.trip
            _state.value = result.fold(
                onSuccess = { LiveState.Finished(it, last) },
                onFailure = { LiveState.Failed(result.appError() ?: AppError.Other(it.toString()), last) },
            )
        }
    }

    /**
     * A fix from the phone's GPS (LocationManager): handed to the trip with its age. Not in a
     * demo trip whose simulation brings its own GPS (the phone is somewhere else).
     */
    fun onPhoneLocation(fix: PhoneFix) {
        val s = _state.value as? LiveState.Recording ?: return
        if (s.trip.demo && demoSource.feedGps) return // the simulated walk brings its own GPS
        val ageS = ((clock.elapsedRealtimeNanos() - fix.elapsedRealtimeNanos) / 1e9).coerceAtLeast(0.0)
        trip?.pushGps(fix, ageS) ?: return
        _state.value = LiveState.Recording(s.trip.copy(gps = s.trip.gps.copy(phoneFixes = s.trip.gps.phoneFixes + 1)))
    }

    /** Back to idle after a finished or failed trip (demo mode re-read). */
    fun dismiss() {
        if (!isActive) _state.value = LiveState.Idle(settings.demoMode)
    }

    companion object {
        /** Positions closer than this to the previous path point replace it, m. */
        const val PATH_MIN_STEP_M = 0.25

        /** The path drawn is thinned to at most this many points. */
        const val PATH_MAX_POINTS = 4000

        /** Pace is shown from this distance on, m (before it, it is noise). */
        const val PACE_MIN_DISTANCE_M = 20.0
    }
}
