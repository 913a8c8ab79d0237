package org.plasys.demo.ui

import android.Manifest
import android.app.Activity
import android.content.Intent
import android.graphics.Bitmap
import android.graphics.Canvas
import android.os.Looper
import android.view.View
import android.view.ViewGroup
import android.widget.Button
import android.widget.TextView
import org.junit.Assert.assertEquals
import org.junit.Assert.assertNotNull
import org.junit.Assert.assertTrue
import org.junit.Test
import org.junit.runner.RunWith
import org.plasys.demo.PlasysApp
import org.plasys.demo.service.RecordingService
import org.plasys.demo.state.LiveState
import org.robolectric.Robolectric
import org.robolectric.RobolectricTestRunner
import org.robolectric.Shadows.shadowOf
import org.robolectric.annotation.Config
import org.robolectric.annotation.GraphicsMode
import java.io.File

/**
 * Each screen started on Robolectric's Android (SDK 35 sandbox: see jvm/pom.xml) with the real
 * app and the real library (demo mode), a few user actions, and a screenshot of each screen in
 * `-Dplasys.screenshots` (android-demo/build/screenshots when run by check.sh).
 */
@RunWith(RobolectricTestRunner::class)
@Config(sdk = [35], application = PlasysApp::class)
@GraphicsMode(GraphicsMode.Mode.NATIVE)
class ScreensSmokeTest {
    private val app: PlasysApp get() = org.robolectric.RuntimeEnvironment.getApplication() as PlasysApp

    @Test
    fun homeOffersTheFourScreensWithDescriptions() {
        val a = Robolectric.buildActivity(MainActivity::class.java).setup().get()
        settle { true }
        val buttons = all<Button>(a.window.decorView)
        assertEquals(listOf("Live trip", "History", "Calibrate", "Shoe module"), buttons.map { it.text.toString() })
        assertTrue("every button says what it opens", buttons.all { !it.contentDescription.isNullOrBlank() })
        screenshot(a, "home")
    }

    @Test
    fun pairExplainsBeforeTheSystemPromptAndMovesOnWhenGranted() {
        val a = Robolectric.buildActivity(PairActivity::class.java).setup().get()
        settle { texts(a).any { it.contains("Nearby devices") } }
        screenshot(a, "pair-explain")
        assertTrue("nothing asked before the explanation", shadowOf(a).lastRequestedPermission == null)
        click(a, "Continue")
        val asked = shadowOf(a).lastRequestedPermission ?: throw AssertionError("no system prompt after Continue")
        assertEquals(listOf(Manifest.permission.BLUETOOTH_SCAN, Manifest.permission.BLUETOOTH_CONNECT), asked.requestedPermissions.toList())
        shadowOf(app).grantPermissions(*asked.requestedPermissions)
        a.onRequestPermissionsResult(asked.requestCode, asked.requestedPermissions, IntArray(asked.requestedPermissions.size))
        settle { texts(a).any { it.contains("precise location") } }
        click(a, "Not now")
        settle { texts(a).any { it.contains("notification") } }
        click(a, "Not now")
        settle { buttons(a).contains("Scan") || texts(a).any { it.contains("Bluetooth") } }
        screenshot(a, "pair-ready")
    }

    @Test
    fun liveRecordsADemoTripInTheServiceAndStopsIt() {
        app.settings.demoMode = true
        app.live.dismiss()
        val a = Robolectric.buildActivity(LiveActivity::class.java).setup().get()
        settle { buttons(a).contains("Start trip") }
        screenshot(a, "live-ready")
        click(a, "Start trip")
        val start = shadowOf(app).nextStartedService ?: throw AssertionError("Start did not start the recording service")
        assertEquals(RecordingService::class.java.name, start.component?.className)
        val service = Robolectric.buildService(RecordingService::class.java, start).create().startCommand(0, 1).get()
        settle(timeoutS = 60.0) { (app.live.state.value as? LiveState.Recording)?.trip?.distanceM?.let { it > 3.0 } == true }
        assertNotNull("the service is in the foreground with its notification", shadowOf(service).lastForegroundNotification)
        screenshot(a, "live-recording")
        assertTrue(texts(a).any { it.startsWith("Link: Streaming") })
        click(a, "Stop")
        val stop = shadowOf(app).nextStartedService ?: throw AssertionError("Stop sent nothing to the service")
        Robolectric.buildService(RecordingService::class.java, stop).create().startCommand(0, 2)
        settle(timeoutS = 60.0) { app.live.state.value is LiveState.Finished }
        screenshot(a, "live-finished")
        val tripId = (app.live.state.value as LiveState.Finished).summary.tripId

        val history = Robolectric.buildActivity(HistoryActivity::class.java).setup().get()
        settle { buttons(history).any { it.contains("m ·") } }
        screenshot(history, "history")
        val detail = Robolectric.buildActivity(
            TripDetailActivity::class.java,
            Intent(app, TripDetailActivity::class.java).putExtra(TripDetailActivity.EXTRA_TRIP, tripId),
        ).setup().get()
        settle { buttons(detail).contains("Export GPX") }
        val path = all<PathView>(detail.window.decorView).single()
        assertTrue("the path describes itself: ${path.contentDescription}", path.contentDescription.contains("from the start"))
        screenshot(detail, "trip-detail")
    }

    @Test
    fun calibrateShowsBothWalksAndRefusesADistanceThatIsNotOne() {
        val a = Robolectric.buildActivity(CalibrateActivity::class.java).setup().get()
        settle { buttons(a).contains("Start known-distance walk") }
        assertTrue(buttons(a).contains("Start guided walk"))
        click(a, "Start known-distance walk") // the distance field is empty
        settle { texts(a).any { it.contains("must be a number of metres") } }
        screenshot(a, "calibrate")
    }

    @Test
    fun calibrateShowsADemoGuidedWalksProgressAndCancelsIt() {
        app.settings.demoMode = true
        val a = Robolectric.buildActivity(CalibrateActivity::class.java).setup().get()
        settle { buttons(a).contains("Start guided walk") }
        click(a, "Start guided walk")
        // The demo walk runs in real time: its first strides come after the still start.
        settle(timeoutS = 60.0) { texts(a).any { it.contains("% done") } }
        assertTrue(texts(a).any { it.contains("with good GPS") })
        assertTrue("the bar says how far along it is", all<android.widget.ProgressBar>(a.window.decorView).single().contentDescription.contains("percent"))
        screenshot(a, "calibrate-walking")
        click(a, "Cancel")
        settle(timeoutS = 30.0) { buttons(a).contains("Start guided walk") }
    }

    // ---- helpers

    /** Runs the main looper until [done] (the library answers from its own threads). */
    private fun settle(timeoutS: Double = 20.0, done: () -> Boolean) {
        val end = System.nanoTime() + (timeoutS * 1e9).toLong()
        while (true) {
            shadowOf(Looper.getMainLooper()).idle()
            if (done()) return
            if (System.nanoTime() > end) throw AssertionError("timed out after $timeoutS s; live state ${app.live.state.value}")
            Thread.sleep(20)
        }
    }

    private fun views(v: View): List<View> =
        listOf(v) + if (v is ViewGroup) (0 until v.childCount).flatMap { views(v.getChildAt(it)) } else emptyList()

    private inline fun <reified T : View> all(v: View): List<T> = views(v).filterIsInstance<T>()

    private fun texts(a: Activity) = all<TextView>(a.window.decorView).filter { it !is Button }.map { it.text.toString() }
    private fun buttons(a: Activity) = all<Button>(a.window.decorView).map { it.text.toString() }

    private fun click(a: Activity, label: String) {
        val b = all<Button>(a.window.decorView).firstOrNull { it.text.toString() == label }
            ?: throw AssertionError("no button \"$label\" among ${buttons(a)}")
        assertTrue("\"$label\" is enabled", b.isEnabled)
        b.performClick()
        shadowOf(Looper.getMainLooper()).idle()
    }

    private fun screenshot(a: Activity, name: String) {
        val dir = System.getProperty("plasys.screenshots") ?: return
        val root = a.window.decorView
        val w = 720
        val h = 1280
        root.measure(View.MeasureSpec.makeMeasureSpec(w, View.MeasureSpec.EXACTLY), View.MeasureSpec.makeMeasureSpec(h, View.MeasureSpec.EXACTLY))
        root.layout(0, 0, w, h)
        val bmp = Bitmap.createBitmap(w, h, Bitmap.Config.ARGB_8888)
        root.draw(Canvas(bmp))
        File(dir).mkdirs()
        File(dir, "$name.png").outputStream().use { bmp.compress(Bitmap.CompressFormat.PNG, 100, it) }
    }
}
