package org.plasys.demo.state

import kotlinx.coroutines.CoroutineScope
import kotlinx.coroutines.Job
import kotlinx.coroutines.flow.MutableStateFlow
import kotlinx.coroutines.flow.StateFlow
import kotlinx.coroutines.flow.asStateFlow
import kotlinx.coroutines.flow.update
import kotlinx.coroutines.launch

/** The scan's phase. */
sealed interface ScanState {
    /** Not scanning. [found] is what the last scan saw (empty before the first). */
    data class Idle(val found: List<FoundModule> = emptyList()) : ScanState

    /** Scanning: modules so far, strongest signal first. */
    data class Scanning(val found: List<FoundModule>) : ScanState
}

/** The pair screen (after the permission flow is Ready). */
data class PairState(
    /** The remembered module, if any. */
    val paired: PairedModule? = null,
    /** Whether the app runs on the simulated module. */
    val demoMode: Boolean = false,
    val scan: ScanState = ScanState.Idle(),
    /** A pair/pairing call in progress (buttons disabled). */
    val busy: Boolean = false,
    /** The last failure, with its way forward in [AppError.action]. */
    val error: AppError? = null,
)

/** Scanning for modules, pairing, forgetting, demo mode. */
class PairPresenter(
    private val gateway: PlasysGateway,
    private val settings: Settings,
    private val scope: CoroutineScope,
) {
    private val _state = MutableStateFlow(PairState(demoMode = settings.demoMode))

    /** The screen. */
    val state: StateFlow<PairState> = _state.asStateFlow()

    private var scanJob: Job? = null

    /** Reads the paired module. */
    fun load(): Job = scope.launch {
        val r = catching { gateway.pairedModule() }
        _state.update { it.copy(paired = r.getOrNull() ?: it.paired, error = r.appError(), demoMode = settings.demoMode) }
    }

    /** Scans for [timeoutS] seconds, listing modules as they answer (restarts a running scan). */
    fun scan(timeoutS: Double = DEFAULT_SCAN_S): Job {
        scanJob?.cancel()
        _state.update { it.copy(scan = ScanState.Scanning(emptyList()), error = null) }
        val job = scope.launch {
            val r = catching {
                gateway.scan(timeoutS).collect { m ->
                    _state.update { s ->
                        val found = ((s.scan as? ScanState.Scanning)?.found ?: emptyList())
                            .filterNot { it.id == m.id } + m
                        s.copy(scan = ScanState.Scanning(sortByStrength(found)))
                    }
                }
            }
            _state.update { s ->
                val found = (s.scan as? ScanState.Scanning)?.found ?: emptyList()
                s.copy(scan = ScanState.Idle(found), error = r.appError())
            }
        }
        scanJob = job
        return job
    }

    /** Stops a running scan (what was found stays listed). */
    fun stopScan() {
        scanJob?.cancel()
        scanJob = null
        _state.update { s -> s.copy(scan = ScanState.Idle((s.scan as? ScanState.Scanning)?.found ?: emptyList())) }
    }

    /** Pairs with [module] and leaves demo mode. */
    fun pair(module: FoundModule): Job {
        stopScan()
        _state.update { it.copy(busy = true, error = null) }
        return scope.launch {
            val r = catching { gateway.pair(module) }
            if (r.isSuccess) settings.demoMode = false
            _state.update { it.copy(busy = false, paired = r.getOrNull() ?: it.paired, error = r.appError(), demoMode = settings.demoMode) }
        }
    }

    /** Forgets the paired module. */
    fun forget(): Job {
        _state.update { it.copy(busy = true, error = null) }
        return scope.launch {
            val r = catching { gateway.forget() }
            _state.update { it.copy(busy = false, paired = if (r.isSuccess) null else it.paired, error = r.appError()) }
        }
    }

    /** Switches demo mode (the simulated module) on or off. */
    fun setDemoMode(on: Boolean) {
        settings.demoMode = on
        _state.update { it.copy(demoMode = on, error = null) }
    }

    /** Clears the error after the user read it. */
    fun dismissError() = _state.update { it.copy(error = null) }

    companion object {
        /** A scan's length when nothing else is asked, s. */
        const val DEFAULT_SCAN_S = 8.0

        /** Strongest first; modules with no signal report last, then by id for a stable order. */
        fun sortByStrength(found: List<FoundModule>): List<FoundModule> =
            found.sortedWith(compareByDescending<FoundModule> { it.rssiDbm ?: Int.MIN_VALUE }.thenBy { it.id })

        /** Signal strength in words (with the number), not in colour: "strong (-48 dBm)". */
        fun signalLabel(rssiDbm: Int?): String = when {
            rssiDbm == null -> "signal unknown"
            rssiDbm >= -60 -> "strong signal ($rssiDbm dBm)"
            rssiDbm >= -80 -> "fair signal ($rssiDbm dBm)"
            else -> "weak signal ($rssiDbm dBm)"
        }
    }
}
