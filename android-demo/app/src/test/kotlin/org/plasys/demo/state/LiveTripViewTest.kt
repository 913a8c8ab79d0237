package org.plasys.demo.state

import org.junit.Assert.assertEquals
import org.junit.Assert.assertSame
import org.junit.Test

/** The live view's reducer: a revised fused track replaces the path drawn before it. */
class LiveTripViewTest {
    private fun walked(vararg ts: Double): LiveTripView =
        ts.fold(LiveTripView(tripId = 1, demo = true)) { v, t ->
            v.apply(LiveEvent.Position(t, eastM = t, northM = 0.0, sigmaM = 0.5, distanceM = t))
        }

    @Test
    fun aRevisedTrackReplacesThePathUpToItsEndAndKeepsWhatCameAfter() {
        // Drawn in the foot's own frame: due east, one metre a second.
        val before = walked(1.0, 2.0, 3.0, 4.0, 5.0)
        // The fusion anchored the trip on GPS: the first four seconds were really due north.
        val revised = listOf(1.0, 2.0, 3.0, 4.0).map { TrackPoint(it, 0.0, it, 2.0) }
        val after = before.apply(LiveEvent.TrackRevised(revision = 1, points = revised))
        assertEquals(1L, after.trackRevision)
        assertEquals(revised + before.path.last(), after.path)
        // Distances and steps are the listener's, not the redraw's.
        assertEquals(before.distanceM, after.distanceM, 0.0)
    }

    @Test
    fun anOlderOrEmptyRevisionChangesNothing() {
        val v = walked(1.0, 2.0, 3.0).apply(
            LiveEvent.TrackRevised(2, listOf(TrackPoint(1.0, 0.0, 1.0, 1.0))),
        )
        assertSame(v, v.apply(LiveEvent.TrackRevised(1, listOf(TrackPoint(1.0, 9.0, 9.0, 1.0)))))
        assertSame(v, v.apply(LiveEvent.TrackRevised(3, emptyList())))
    }
}
