package org.plasys.demo.state

import kotlinx.coroutines.CoroutineScope
import kotlinx.coroutines.Job
import kotlinx.coroutines.flow.MutableStateFlow
import kotlinx.coroutines.flow.StateFlow
import kotlinx.coroutines.flow.asStateFlow
import kotlinx.coroutines.launch

/** Which calibration walk. */
sealed interface CalibrationKind {
    /** GPS-aided: walk outdoors, the library compares the inertial path with GPS. */
    data object Guided : CalibrationKind

    /** Walk a distance measured beforehand (a running track, a measured corridor). */
    data class KnownDistance(val distanceM: Double) : CalibrationKind
}

/** The calibrate screen's phase. */
sealed interface CalibrationState {
    /** The choice of walk, the current profile and its reset. */
    data class Intro(
        val profile: Profile?,
        /** Reset pressed: the confirmation is up. */
        val confirmingReset: Boolean = false,
        val error: AppError? = null,
    ) : CalibrationState

    data class Starting(val kind: CalibrationKind) : CalibrationState

    /**
     * Walking: what to do and how far along. [demoWalkOver]: demo mode only, the simulated
     * walk has been delivered (the walker would have stopped): press Finish.
     */
    data class Walking(
        val kind: CalibrationKind,
        val progress: CalibrationProgress?,
        val demoWalkOver: Boolean = false,
    ) : CalibrationState

    /** Finish pressed: the library is deciding. */
    data class Finishing(val kind: CalibrationKind, val progress: CalibrationProgress?) : CalibrationState

    /** The walk's outcome: the new profile, or why it was not used. */
    data class Done(val kind: CalibrationKind, val outcome: CalibrationOutcome) : CalibrationState

    data class Failed(val kind: CalibrationKind, val error: AppError) : CalibrationState
}

/** The guided calibration walk, the known-distance walk, the profile and its reset. */
class CalibratePresenter(
    private val gateway: PlasysGateway,
    private val settings: Settings,
    private val clock: MonotonicClock,
    private val scope: CoroutineScope,
    /** The demo walk: 400 m (enough GPS for the library to converge), 4x real time. */
    private val demoSource: TripSource.Simulated = TripSource.Simulated(distanceM = 400.0, seed = 7, pace = 4.0),
) {
    private val _state = MutableStateFlow<CalibrationState>(CalibrationState.Intro(profile = null))

    /** The screen. */
    val state: StateFlow<CalibrationState> = _state.asStateFlow()

    @Volatile private var walk: CalibrationWalk? = null
    private var walkSource: TripSource = TripSource.PairedModule
    private var collector: Job? = null
    private var watcher: Job? = null

    /** Loads the profile (back to the intro from a finished walk). */
    fun load(): Job {
        val keep = (_state.value as? CalibrationState.Intro)?.profile
        _state.value = CalibrationState.Intro(keep)
        return scope.launch {
            val r = catching { gateway.profile(profileModule()) }
            _state.value = CalibrationState.Intro(r.getOrNull() ?: keep, error = r.appError())
        }
    }

    /** Starts the guided (GPS-aided) walk. */
    fun startGuided(): Job? = begin(CalibrationKind.Guided) { gateway.startCalibrationWalk(it) }

    /**
     * Starts the known-distance walk of [distanceText] metres as typed by the user; a value that is
     * not a number in [MIN_KNOWN_DISTANCE_M]..[MAX_KNOWN_DISTANCE_M] is refused with the evidence.
     */
    fun startKnownDistance(distanceText: String): Job? {
        val d = distanceText.trim().replace(',', '.').toDoubleOrNull()
        if (d == null || !d.isFinite() || d < MIN_KNOWN_DISTANCE_M || d > MAX_KNOWN_DISTANCE_M) {
            val intro = _state.value as? CalibrationState.Intro ?: CalibrationState.Intro(null)
            _state.value = intro.copy(
                error = AppError.InvalidInput(
                    "the walked distance must be a number of metres from ${MIN_KNOWN_DISTANCE_M.toInt()} " +
                        "to ${MAX_KNOWN_DISTANCE_M.toInt()}, got \"${distanceText.trim()}\"",
                ),
            )
            return null
        }
        return begin(CalibrationKind.KnownDistance(d)) { gateway.startKnownDistanceWalk(it, d) }
    }

    /** Ends the walk: the outcome replaces the progress. */
    fun finish(): Job? {
        val s = _state.value as? CalibrationState.Walking ?: return null
        val w = walk ?: return null
        _state.value = CalibrationState.Finishing(s.kind, s.progress)
        watcher?.cancel()
        watcher = null
        return scope.launch {
            val r = catching { w.finish() }
            if (r.isFailure) collector?.cancel() // nothing more to show; do not wait for the updates to end
            collector?.join()
            collector = null
            walk = null
            val outcome = r.getOrNull()
            // In demo mode, the walk names the simulated module whose profile the screen shows.
            val module = when (outcome) {
                is CalibrationOutcome.Accepted -> outcome.profile.moduleId
                is CalibrationOutcome.Refused -> outcome.moduleId
                null -> null
            }
            if (settings.demoMode && module != null) settings.demoModuleId = module
            _state.value = r.fold(
                onSuccess = { CalibrationState.Done(s.kind, it) },
                onFailure = { CalibrationState.Failed(s.kind, r.appError() ?: AppError.Other(it.toString())) },
            )
        }
    }

    /** Abandons the walk; back to the intro. */
    fun cancel(): Job? {
        val w = walk ?: return null
        walk = null
        watcher?.cancel()
        watcher = null
        return scope.launch {
            collector?.cancel()
            collector = null
            catching { w.cancel() }
            load().join()
        }
    }

    /** A phone GPS fix, handed to the walk with its age. */
    fun onPhoneLocation(fix: PhoneFix) {
        if (_state.value !is CalibrationState.Walking) return
        if (walkSource.let { it is TripSource.Simulated && it.feedGps }) return // the simulation has its own GPS
        val ageS = ((clock.elapsedRealtimeNanos() - fix.elapsedRealtimeNanos) / 1e9).coerceAtLeast(0.0)
        walk?.pushGps(fix, ageS)
    }

    /** Reset pressed: asks for confirmation. */
    fun askReset() {
        val s = _state.value as? CalibrationState.Intro ?: return
        _state.value = s.copy(confirmingReset = true)
    }

    /** Reset declined. */
    fun cancelReset() {
        val s = _state.value as? CalibrationState.Intro ?: return
        _state.value = s.copy(confirmingReset = false)
    }

    /** Reset confirmed: the profile goes back to the defaults. */
    fun confirmReset(): Job? {
        val s = _state.value as? CalibrationState.Intro ?: return null
        if (!s.confirmingReset) return null
        _state.value = s.copy(confirmingReset = false)
        return scope.launch {
            val r = catching { gateway.resetProfile(profileModule()) }
            _state.value = CalibrationState.Intro(r.getOrNull() ?: s.profile, error = r.appError())
        }
    }

    private fun source(): TripSource = if (settings.demoMode) demoSource else TripSource.PairedModule

    /**
     * Whose profile the screen shows: the paired module's (null), or in demo mode the
     * simulated module's, once a demo walk named it (before that, the "default" profile it
     * would start from).
     */
    private fun profileModule(): String? =
        if (settings.demoMode) settings.demoModuleId ?: DEFAULT_PROFILE else null

    private fun begin(kind: CalibrationKind, open: suspend (TripSource) -> CalibrationWalk): Job? {
        if (walk != null || _state.value !is CalibrationState.Intro) return null
        _state.value = CalibrationState.Starting(kind)
        val source = source()
        walkSource = source
        return scope.launch {
            val r = catching { open(source) }
            val w = r.getOrElse {
                _state.value = CalibrationState.Failed(kind, r.appError() ?: AppError.Other(it.toString()))
                return@launch
            }
            walk = w
            _state.value = CalibrationState.Walking(kind, null)
            if (source is TripSource.Simulated) {
                watcher = scope.launch {
                    while (walk === w) {
                        if (catching { w.awaitSimulatedWalkEnd(WATCH_STEP_S) }.getOrDefault(false)) {
                            val now = _state.value
                            if (walk === w && now is CalibrationState.Walking) _state.value = now.copy(demoWalkOver = true)
                            break
                        }
                    }
                }
            }
            collector = scope.launch {
                w.progress.collect { p ->
                    when (val s = _state.value) {
                        is CalibrationState.Walking -> _state.value = s.copy(progress = p)
                        is CalibrationState.Finishing -> _state.value = s.copy(progress = p)
                        else -> Unit
                    }
                }
            }
        }
    }

    companion object {
        /** Shortest known-distance walk accepted here, m (shorter walks say little about stride length). */
        const val MIN_KNOWN_DISTANCE_M = 20.0

        /** Longest, m. */
        const val MAX_KNOWN_DISTANCE_M = 5000.0

        /** The library's name of the user's earlier (not per-module) profile. */
        const val DEFAULT_PROFILE = "default"

        /** Demo mode: how long one wait for the end of the simulated walk blocks, s. */
        private const val WATCH_STEP_S = 1.0

        /** What the guided walk asks of the walker. */
        const val GUIDED_INSTRUCTIONS =
            "Go outdoors where the sky is open. Stand still for two seconds, then walk at your usual " +
                "pace for a few minutes, along streets or paths (not in circles). Keep the phone with you. " +
                "The app compares your steps with GPS and learns your stride."

        /** What the known-distance walk asks. */
        const val KNOWN_DISTANCE_INSTRUCTIONS =
            "Mark a start and an end a known distance apart (one lap of a running track is 400 m). " +
                "Stand still at the start for two seconds, walk to the end at your usual pace, stop, then press Finish."
    }
}
