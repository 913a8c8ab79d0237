package org.plasys.demo.ui

import android.app.Activity
import android.app.AlertDialog
import android.content.Context
import android.graphics.Typeface
import android.os.Bundle
import android.util.TypedValue
import android.view.View
import android.view.ViewGroup
import android.widget.Button
import android.widget.LinearLayout
import android.widget.ScrollView
import android.widget.TextView
import kotlinx.coroutines.CoroutineScope
import kotlinx.coroutines.Dispatchers
import kotlinx.coroutines.SupervisorJob
import kotlinx.coroutines.cancel
import kotlinx.coroutines.flow.Flow
import kotlinx.coroutines.launch
import org.plasys.demo.PlasysApp
import org.plasys.demo.state.AppError

/*
 * The views, built in code on the framework API alone (no AndroidX, no XML resources: the app
 * compiles against android-all here). Text sizes are in sp, so they follow the user's font
 * scale; every control has a content description; state is always written out in words.
 */

/** Density-independent pixels to pixels. */
fun Context.dp(v: Float): Int =
    TypedValue.applyDimension(TypedValue.COMPLEX_UNIT_DIP, v, resources.displayMetrics).toInt()

/** Body text: 87 % black, contrast 15:1 on the light background. */
const val TEXT_COLOR: Int = 0xDE000000.toInt()

/** Text sizes, sp. */
object TextSize {
    const val TITLE = 24f
    const val BIG_NUMBER = 34f
    const val BODY = 17f
    const val SMALL = 14f
}

/** A text view, size in sp. */
fun Context.label(text: CharSequence = "", sizeSp: Float = TextSize.BODY, bold: Boolean = false): TextView =
    TextView(this).apply {
        this.text = text
        setTextSize(TypedValue.COMPLEX_UNIT_SP, sizeSp)
        if (bold) setTypeface(typeface, Typeface.BOLD)
        setTextColor(TEXT_COLOR) // the theme's default grey is too faint on its background
        setPadding(0, dp(4f), 0, dp(4f))
    }

/** A button whose content description says what it does (read by TalkBack). */
fun Context.button(text: String, description: String = text, onClick: () -> Unit): Button =
    Button(this).apply {
        this.text = text
        contentDescription = description
        setTextSize(TypedValue.COMPLEX_UNIT_SP, TextSize.BODY)
        minHeight = dp(48f) // the touch target guideline
        setOnClickListener { onClick() }
    }

/** A vertical column with the screen's padding. */
fun Context.column(): LinearLayout = LinearLayout(this).apply {
    orientation = LinearLayout.VERTICAL
    val p = dp(16f)
    setPadding(p, p, p, p)
}

/** [content] in a vertical scroll view (large fonts never cut text off). */
fun Context.scrolling(content: View): ScrollView = ScrollView(this).apply {
    isFillViewport = true
    addView(content, ViewGroup.LayoutParams(ViewGroup.LayoutParams.MATCH_PARENT, ViewGroup.LayoutParams.WRAP_CONTENT))
}

/** Adds [views] to this layout, full width. */
fun LinearLayout.addAll(vararg views: View) {
    for (v in views) addView(v, LinearLayout.LayoutParams(ViewGroup.LayoutParams.MATCH_PARENT, ViewGroup.LayoutParams.WRAP_CONTENT))
}

/**
 * An Activity that observes presenter state while it is started. Without AndroidX lifecycle,
 * the scope is opened in onStart and cancelled in onStop (the presenters live in the
 * Application, so nothing is lost when the screen goes).
 */
abstract class ScreenActivity : Activity() {
    /** The app's presenters and library. */
    protected val app: PlasysApp get() = application as PlasysApp

    private var started: CoroutineScope? = null

    /** The screen's root column (inside a scroll view). */
    protected lateinit var root: LinearLayout

    override fun onCreate(savedInstanceState: Bundle?) {
        super.onCreate(savedInstanceState)
        root = column()
        setContentView(scrolling(root))
    }

    override fun onStart() {
        super.onStart()
        val scope = CoroutineScope(SupervisorJob() + Dispatchers.Main.immediate)
        started = scope
        observe(scope)
    }

    override fun onStop() {
        started?.cancel()
        started = null
        super.onStop()
    }

    /** Starts collecting the presenters' state in [scope] (called from onStart). */
    protected abstract fun observe(scope: CoroutineScope)

    /** Collects [flow] on the main thread while the screen is started. */
    protected fun <T> CoroutineScope.render(flow: Flow<T>, block: (T) -> Unit) {
        launch { flow.collect { block(it) } }
    }

    /** The error with its one way forward; [onAction] runs that action, [onDismiss] clears it. */
    protected fun errorBox(error: AppError, onAction: () -> Unit): View = column().apply {
        setPadding(0, dp(8f), 0, dp(8f))
        addAll(
            label("Problem: ${error.message}", TextSize.BODY, bold = true).apply {
                contentDescription = "Problem: ${error.message}"
            },
            button(error.action.label, "${error.action.label} (${error.message})") { onAction() },
        )
    }

    /** A yes/no confirmation dialog (framework AlertDialog). */
    protected fun confirm(title: String, message: String, yes: String, onYes: () -> Unit, onNo: () -> Unit) {
        AlertDialog.Builder(this)
            .setTitle(title)
            .setMessage(message)
            .setPositiveButton(yes) { _, _ -> onYes() }
            .setNegativeButton("Cancel") { _, _ -> onNo() }
            .setOnCancelListener { onNo() }
            .show()
    }
}
