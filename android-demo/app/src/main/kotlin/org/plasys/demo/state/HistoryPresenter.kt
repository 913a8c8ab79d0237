package org.plasys.demo.state

import kotlinx.coroutines.CoroutineScope
import kotlinx.coroutines.Job
import kotlinx.coroutines.flow.MutableStateFlow
import kotlinx.coroutines.flow.StateFlow
import kotlinx.coroutines.flow.asStateFlow
import kotlinx.coroutines.flow.update
import kotlinx.coroutines.launch

/** The history list. */
data class HistoryListState(
    /** Trips, newest first. */
    val rows: List<TripRow> = emptyList(),
    /** A page is loading. */
    val loading: Boolean = false,
    /** More trips exist beyond [rows]. */
    val canLoadMore: Boolean = false,
    val error: AppError? = null,
)

/** What the trip detail is busy with (buttons disabled, a progress line shown). */
enum class DetailWork(val label: String) {
    EXPORTING("Exporting…"),
    DELETING("Deleting…"),
    REPROCESSING("Reprocessing…"),
}

/** The trip detail screen. */
sealed interface TripDetailState {
    /** Nothing open. */
    data object Closed : TripDetailState

    data class Loading(val tripId: Long) : TripDetailState

    data class Shown(
        val detail: TripDetail,
        val work: DetailWork? = null,
        /** Delete pressed: the confirmation is up. */
        val confirmingDelete: Boolean = false,
        /** An export ready to be shared (the UI writes it, shares it, then calls [HistoryPresenter.shareHandled]). */
        val share: ExportedTrip? = null,
        val error: AppError? = null,
    ) : TripDetailState

    /** The trip was deleted (the screen closes). */
    data class Deleted(val tripId: Long) : TripDetailState

    data class Failed(val tripId: Long, val error: AppError) : TripDetailState
}

/** Trip history: the list (paged), one trip's detail, export, delete with confirmation, reprocess. */
class HistoryPresenter(
    private val gateway: PlasysGateway,
    private val scope: CoroutineScope,
    private val pageSize: Int = PAGE_SIZE,
) {
    private val _list = MutableStateFlow(HistoryListState())
    private val _detail = MutableStateFlow<TripDetailState>(TripDetailState.Closed)

    /** The list. */
    val list: StateFlow<HistoryListState> = _list.asStateFlow()

    /** The open trip. */
    val detail: StateFlow<TripDetailState> = _detail.asStateFlow()

    /** Reloads the first page. */
    fun refresh(): Job {
        _list.update { it.copy(loading = true, error = null) }
        return scope.launch {
            val r = catching { gateway.listTrips(pageSize + 1, 0) }
            _list.value = r.fold(
                onSuccess = { HistoryListState(rows = it.take(pageSize), canLoadMore = it.size > pageSize) },
                onFailure = { _list.value.copy(loading = false, error = r.appError()) },
            )
        }
    }

    /** Appends the next page. */
    fun loadMore(): Job? {
        val s = _list.value
        if (s.loading || !s.canLoadMore) return null
        _list.update { it.copy(loading = true) }
        return scope.launch {
            val r = catching { gateway.listTrips(pageSize + 1, s.rows.size.toLong()) }
            _list.value = r.fold(
                onSuccess = { page ->
                    val known = s.rows.map { it.id }.toSet()
                    HistoryListState(
                        rows = s.rows + page.take(pageSize).filterNot { it.id in known },
                        canLoadMore = page.size > pageSize,
                    )
                },
                onFailure = { s.copy(loading = false, error = r.appError()) },
            )
        }
    }

    /** Opens trip [id]. */
    fun open(id: Long): Job {
        _detail.value = TripDetailState.Loading(id)
        return scope.launch {
            val r = catching { gateway.trip(id) }
            _detail.value = r.fold(
                onSuccess = { TripDetailState.Shown(it) },
                onFailure = { TripDetailState.Failed(id, r.appError() ?: AppError.Other(it.toString())) },
            )
        }
    }

    /** Closes the detail. */
    fun close() {
        _detail.value = TripDetailState.Closed
    }

    /** Exports the open trip; the result appears in [TripDetailState.Shown.share]. */
    fun export(format: ExportFormat): Job? = work(DetailWork.EXPORTING) { s ->
        val file = gateway.export(s.detail.row.id, format)
        s.copy(work = null, share = file)
    }

    /** The UI has shared (or failed to share) the export. */
    fun shareHandled() = _detail.update { (it as? TripDetailState.Shown)?.copy(share = null) ?: it }

    /** Delete pressed: asks for confirmation. */
    fun askDelete() = _detail.update { (it as? TripDetailState.Shown)?.copy(confirmingDelete = true) ?: it }

    /** The confirmation was declined. */
    fun cancelDelete() = _detail.update { (it as? TripDetailState.Shown)?.copy(confirmingDelete = false) ?: it }

    /** The confirmation was accepted: deletes, then refreshes the list. Does nothing unless confirming. */
    fun confirmDelete(): Job? {
        val s = _detail.value as? TripDetailState.Shown ?: return null
        if (!s.confirmingDelete) return null
        _detail.value = s.copy(confirmingDelete = false, work = DetailWork.DELETING, error = null)
        return scope.launch {
            val r = catching { gateway.deleteTrip(s.detail.row.id) }
            if (r.isSuccess) {
                _detail.value = TripDetailState.Deleted(s.detail.row.id)
                _list.update { l -> l.copy(rows = l.rows.filterNot { it.id == s.detail.row.id }) }
            } else {
                _detail.value = s.copy(work = null, confirmingDelete = false, error = r.appError())
            }
        }
    }

    /** Reprocesses the open trip with [method]; the detail and its list row are replaced. */
    fun reprocess(method: String): Job? = work(DetailWork.REPROCESSING) { s ->
        val d = gateway.reprocess(s.detail.row.id, method)
        _list.update { l -> l.copy(rows = l.rows.map { if (it.id == d.row.id) d.row else it }) }
        TripDetailState.Shown(d)
    }

    /** Clears the detail's error. */
    fun dismissError() = _detail.update { (it as? TripDetailState.Shown)?.copy(error = null) ?: it }

    private fun work(kind: DetailWork, block: suspend (TripDetailState.Shown) -> TripDetailState.Shown): Job? {
        val s = _detail.value as? TripDetailState.Shown ?: return null
        if (s.work != null) return null
        _detail.value = s.copy(work = kind, error = null)
        return scope.launch {
            val r = catching { block(s) }
            _detail.value = r.getOrElse { s.copy(work = null, error = r.appError()) }
        }
    }

    companion object {
        /** Trips per page. */
        const val PAGE_SIZE = 30

        /** A row's state in words (an interrupted trip is marked in text, not only in colour). */
        fun stateLabel(state: TripState): String = when (state) {
            TripState.RECORDING -> "recording"
            TripState.FINISHED -> "finished"
            TripState.INTERRUPTED -> "interrupted (reprocess to recover the path)"
        }
    }
}
