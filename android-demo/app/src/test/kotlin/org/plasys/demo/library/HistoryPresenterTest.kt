package org.plasys.demo.library

import kotlinx.coroutines.runBlocking
import org.junit.After
import org.junit.Assert.assertEquals
import org.junit.Assert.assertFalse
import org.junit.Assert.assertNull
import org.junit.Assert.assertTrue
import org.junit.Rule
import org.junit.Test
import org.junit.rules.Timeout
import org.plasys.demo.state.AppError
import org.plasys.demo.state.ExportFormat
import org.plasys.demo.state.HistoryPresenter
import org.plasys.demo.state.InMemorySettings
import org.plasys.demo.state.LivePresenter
import org.plasys.demo.state.LiveState
import org.plasys.demo.state.TripDetailState
import org.plasys.demo.state.TripState
import org.plasys.demo.state.TripSummary
import java.io.ByteArrayInputStream
import javax.xml.parsers.DocumentBuilderFactory

/** History after real trips: list, detail, export, reprocess, delete with confirmation. */
class HistoryPresenterTest {
    private val lib = LibraryFixture()

    /** A hang (a trip that never stops) fails the test instead of the whole CI run. */
    @get:Rule
    val timeout: Timeout = Timeout.seconds(120)

    @After
    fun tearDown() = lib.close()

    private fun recordTrip(distanceM: Double = 15.0): TripSummary {
        val live = LivePresenter(lib.gateway, InMemorySettings(demoMode = true), lib.clock, lib.scope, LibraryFixture.quickWalk(distanceM))
        live.start()
        // The live distance is the last fused stride's: it lags the walk by a stride or two
        // until the stop publishes the final (stored) one.
        lib.await(live.state, what = "most of the walk") { it is LiveState.Recording && it.trip.distanceM > distanceM * 0.6 }
        Thread.sleep(1500)
        runBlocking { live.stop()?.join() }
        return (live.state.value as LiveState.Finished).summary
    }

    @Test
    fun aFinishedTripIsListedFirstWithTheDistanceTheLiveScreenShowed() {
        val first = recordTrip()
        val second = recordTrip()
        val history = HistoryPresenter(lib.gateway, lib.scope, pageSize = 1)
        runBlocking { history.refresh().join() }
        val page = history.list.value
        assertEquals("newest first, one per page", listOf(second.tripId), page.rows.map { it.id })
        assertTrue(page.canLoadMore)
        val row = page.rows[0]
        assertEquals(TripState.FINISHED, row.state)
        assertEquals(second.distanceM, row.distanceM!!, 1e-9)
        assertEquals("ekf", row.method)
        runBlocking { history.loadMore()!!.join() }
        assertEquals(listOf(second.tripId, first.tripId), history.list.value.rows.map { it.id })
        assertFalse(history.list.value.canLoadMore)
    }

    @Test
    fun theDetailHasThePathWithUncertaintyAndExportsGpxThatParses() {
        val trip = recordTrip()
        val history = HistoryPresenter(lib.gateway, lib.scope)
        runBlocking { history.open(trip.tripId).join() }
        val shown = history.detail.value as TripDetailState.Shown
        assertTrue("a path: ${shown.detail.track.size} points", shown.detail.track.size >= 5)
        assertTrue(shown.detail.track.all { it.sigmaM.isFinite() && it.sigmaM >= 0 })
        assertTrue("reprocessing offers the methods", shown.detail.methods.containsAll(listOf("ekf", "ekf-smoothed")))

        runBlocking { history.export(ExportFormat.GPX)!!.join() }
        val share = (history.detail.value as TripDetailState.Shown).share ?: throw AssertionError("no export to share")
        assertEquals("plasys-trip-${trip.tripId}.gpx", share.fileName)
        assertEquals("application/gpx+xml", share.mimeType)
        val doc = DocumentBuilderFactory.newInstance().apply { isNamespaceAware = true }.newDocumentBuilder()
            .parse(ByteArrayInputStream(share.text.toByteArray()))
        assertEquals("gpx", doc.documentElement.localName)
        assertTrue("track points in the GPX", doc.getElementsByTagNameNS("*", "trkpt").length >= 5)
        history.shareHandled()
        assertNull((history.detail.value as TripDetailState.Shown).share)

        runBlocking { history.export(ExportFormat.GEOJSON)!!.join() }
        val geo = (history.detail.value as TripDetailState.Shown).share!!
        assertTrue(geo.text.contains("\"FeatureCollection\"") || geo.text.contains("\"Feature\""))
    }

    @Test
    fun reprocessReplacesTheTrackWithTheChosenMethod() {
        val trip = recordTrip()
        val history = HistoryPresenter(lib.gateway, lib.scope)
        runBlocking {
            history.refresh().join()
            history.open(trip.tripId).join()
            history.reprocess("ekf-smoothed")!!.join()
        }
        val shown = history.detail.value as TripDetailState.Shown
        assertNull(shown.error)
        assertEquals("the detail shows the new track", "ekf-smoothed", shown.detail.row.method)
        assertEquals("the list row is replaced by it", "ekf-smoothed", history.list.value.rows.single().method)
        assertTrue(shown.detail.track.size >= 5)
        runBlocking { history.reprocess("no-such-method")!!.join() }
        val refused = (history.detail.value as TripDetailState.Shown).error
        assertTrue(refused.toString(), refused is AppError.InvalidInput && refused.message.contains("no-such-method"))
    }

    @Test
    fun deleteNeedsConfirmationThenTheTripIsGone() {
        val trip = recordTrip()
        val history = HistoryPresenter(lib.gateway, lib.scope)
        runBlocking {
            history.refresh().join()
            history.open(trip.tripId).join()
        }
        assertNull("nothing is deleted without the confirmation", history.confirmDelete())
        history.askDelete()
        history.cancelDelete()
        assertNull(history.confirmDelete())
        runBlocking { history.refresh().join() }
        assertEquals(1, history.list.value.rows.size)

        runBlocking { history.open(trip.tripId).join() }
        history.askDelete()
        assertTrue((history.detail.value as TripDetailState.Shown).confirmingDelete)
        runBlocking { history.confirmDelete()!!.join() }
        assertEquals(TripDetailState.Deleted(trip.tripId), history.detail.value)
        runBlocking { history.refresh().join() }
        assertTrue(history.list.value.rows.isEmpty())
        runBlocking { history.open(trip.tripId).join() }
        val failed = history.detail.value as TripDetailState.Failed
        assertTrue(failed.error.toString(), failed.error is AppError.TripNotFound)
    }
}
