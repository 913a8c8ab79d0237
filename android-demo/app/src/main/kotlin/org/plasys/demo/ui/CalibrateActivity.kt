package org.plasys.demo.ui

import android.os.Bundle
import android.text.InputType
import android.util.TypedValue
import android.view.WindowManager
import android.widget.EditText
import android.widget.ProgressBar
import kotlinx.coroutines.CoroutineScope
import org.plasys.demo.platform.GpsFeed
import org.plasys.demo.state.CalibratePresenter
import org.plasys.demo.state.CalibrationKind
import org.plasys.demo.state.CalibrationOutcome
import org.plasys.demo.state.CalibrationProgress
import org.plasys.demo.state.CalibrationState
import org.plasys.demo.state.Format

/**
 * Calibration: the guided (GPS-aided) walk, the known-distance walk, the profile and its
 * reset. A walk is a few minutes with the screen on (kept on here); the phone's GPS is fed to
 * the guided walk while this screen is started.
 */
class CalibrateActivity : ScreenActivity() {
    private val body by lazy { column().apply { setPadding(0, 0, 0, 0) } }
    private val distanceInput by lazy {
        EditText(this).apply {
            hint = "Walked distance, m"
            contentDescription = "Known walked distance in metres"
            inputType = InputType.TYPE_CLASS_NUMBER or InputType.TYPE_NUMBER_FLAG_DECIMAL
            setTextSize(TypedValue.COMPLEX_UNIT_SP, TextSize.BODY)
        }
    }
    private lateinit var gps: GpsFeed
    private var resetShown = false

    override fun onCreate(savedInstanceState: Bundle?) {
        super.onCreate(savedInstanceState)
        title = "Calibrate"
        gps = GpsFeed(this) { app.calibrate.onPhoneLocation(it) }
        root.addAll(label("Calibrate", TextSize.TITLE, bold = true), body)
        if (app.calibrate.state.value is CalibrationState.Intro) app.calibrate.load()
    }

    override fun onStart() {
        super.onStart()
        gps.start()
    }

    override fun onStop() {
        gps.stop()
        super.onStop()
    }

    override fun observe(scope: CoroutineScope) {
        scope.render(app.calibrate.state) { show(it) }
    }

    private fun show(s: CalibrationState) {
        body.removeAllViews()
        val walking = s is CalibrationState.Walking || s is CalibrationState.Finishing
        if (walking) window.addFlags(WindowManager.LayoutParams.FLAG_KEEP_SCREEN_ON)
        else window.clearFlags(WindowManager.LayoutParams.FLAG_KEEP_SCREEN_ON)
        when (s) {
            is CalibrationState.Intro -> intro(s)
            is CalibrationState.Starting -> body.addAll(label("Connecting to the shoe module…"))
            is CalibrationState.Walking -> {
                progress(s.kind, s.progress)
                if (s.demoWalkOver) body.addAll(label("The simulated walk is over: press Finish.", TextSize.BODY, bold = true))
                body.addAll(
                    button("Finish", "Finish the calibration walk") { app.calibrate.finish() },
                    button("Cancel", "Abandon the walk; nothing is learned") { app.calibrate.cancel() },
                )
            }
            is CalibrationState.Finishing -> {
                progress(s.kind, s.progress)
                body.addAll(label("Working out the result…"))
            }
            is CalibrationState.Done -> {
                when (val o = s.outcome) {
                    is CalibrationOutcome.Accepted -> body.addAll(
                        label("Calibrated", TextSize.TITLE, bold = true),
                        label(o.summary),
                        label("Distance scale now ${"%.3f".format(o.profile.distanceScale)}, from ${o.profile.walks} walk(s)."),
                    )
                    is CalibrationOutcome.Refused -> {
                        body.addAll(
                            label("Not used for calibration", TextSize.TITLE, bold = true),
                            label("Your profile is unchanged. Why:"),
                        )
                        for (r in o.reasons) body.addAll(label("• $r"))
                    }
                }
                body.addAll(button("Done", "Back to calibration") { app.calibrate.load() })
            }
            is CalibrationState.Failed -> body.addAll(errorBox(s.error) { app.calibrate.load() })
        }
    }

    private fun intro(s: CalibrationState.Intro) {
        val p = s.profile
        body.addAll(
            label("Your profile", bold = true),
            label(
                when {
                    p == null -> "Loading…"
                    p.isDefault -> "Not calibrated: the defaults are used."
                    else -> "Distance scale ${"%.3f".format(p.distanceScale)}, from ${p.walks} walk(s), " +
                        "${Format.metres(p.metresWalked)} in all."
                },
            ),
        )
        if (p != null) {
            val whose = if (p.moduleId == CalibratePresenter.DEFAULT_PROFILE) "your earlier profile" else "module ${p.moduleId}"
            body.addAll(label(if (p.inherited) "Inherited from your earlier profile (this module has none of its own yet)." else "Profile of $whose.", TextSize.SMALL))
        }
        p?.details?.forEach { body.addAll(label(it, TextSize.SMALL)) }
        s.error?.let { e -> body.addAll(errorBox(e) { app.calibrate.load() }) }
        body.addAll(
            label("Guided walk (GPS)", bold = true),
            label(CalibratePresenter.GUIDED_INSTRUCTIONS, TextSize.SMALL),
        )
        if (!app.settings.demoMode && !gps.permitted()) {
            body.addAll(
                label(
                    "Precise location is not allowed, so the guided walk has no GPS and will not count. " +
                        "Allow it on the shoe module screen, or use the known-distance walk.",
                    TextSize.SMALL,
                    bold = true,
                ),
            )
        }
        body.addAll(
            button("Start guided walk", "Start the GPS-aided calibration walk") { app.calibrate.startGuided() },
            label("Known-distance walk", bold = true),
            label(CalibratePresenter.KNOWN_DISTANCE_INSTRUCTIONS, TextSize.SMALL),
            distanceInput,
            button("Start known-distance walk", "Start the known-distance calibration walk") {
                app.calibrate.startKnownDistance(distanceInput.text.toString())
            },
        )
        if (p != null && !p.isDefault && !p.inherited) {
            body.addAll(button("Reset profile…", "Reset the profile to the defaults") { app.calibrate.askReset() })
        }
        if (s.confirmingReset && !resetShown) {
            resetShown = true
            confirm(
                "Reset the profile?",
                "Trips are navigated with the defaults again. The calibration walks stay stored.",
                "Reset",
                onYes = { resetShown = false; app.calibrate.confirmReset() },
                onNo = { resetShown = false; app.calibrate.cancelReset() },
            )
        }
    }

    private fun progress(kind: CalibrationKind, p: CalibrationProgress?) {
        val what = when (kind) {
            CalibrationKind.Guided -> "Guided walk"
            is CalibrationKind.KnownDistance -> "Known-distance walk (${Format.metres(kind.distanceM)})"
        }
        body.addAll(label(what, TextSize.TITLE, bold = true))
        if (p == null) {
            body.addAll(label("Waiting for the first samples…"))
            return
        }
        val pct = (p.fractionDone.coerceIn(0.0, 1.0) * 100).toInt()
        val numbers = when (kind) {
            CalibrationKind.Guided ->
                "${Format.metres(p.distanceM)} with good GPS · ${Format.duration(p.tS)} · " +
                    "${p.usableFixes} GPS fixes used, ${p.rejectedFixes} rejected" +
                    (p.scaleSigma?.let { " · distance scale known to ${"%.2f".format(100.0 * it)} %" } ?: "")
            is CalibrationKind.KnownDistance ->
                "${Format.metres(p.distanceM)} of ${Format.metres(kind.distanceM)} walked · ${Format.duration(p.tS)}"
        }
        body.addAll(
            label(p.phase.label, TextSize.BODY, bold = true),
            label(p.instruction, TextSize.BODY, bold = true),
            ProgressBar(this, null, android.R.attr.progressBarStyleHorizontal).apply {
                max = 100
                progress = pct
                contentDescription = "$pct percent of the walk done"
            },
            label("$pct % done · $numbers"),
        )
        for (n in p.notes) body.addAll(label("• $n", TextSize.SMALL))
    }
}
