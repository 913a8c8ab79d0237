package org.plasys.demo.ui

import android.content.Context
import android.graphics.Canvas
import android.graphics.Color
import android.graphics.Paint
import android.graphics.Path
import android.util.TypedValue
import android.view.View
import org.plasys.demo.state.Format
import org.plasys.demo.state.PathGeometry
import org.plasys.demo.state.TrackPoint

/**
 * The walked path in local metres (east right, north up, equal scale), each point's 1-sigma
 * horizontal uncertainty drawn as a shaded disc, a scale bar, and the start (square, "Start")
 * and the newest point (triangle, "Now"/"End"): shapes and words, not colour alone. The
 * content description says the same for TalkBack.
 */
class PathView(context: Context) : View(context) {
    private var points: List<TrackPoint> = emptyList()
    private var finished = false

    private val line = Paint(Paint.ANTI_ALIAS_FLAG).apply {
        style = Paint.Style.STROKE
        strokeWidth = context.dp(3f).toFloat()
        color = Color.rgb(0x1a, 0x4f, 0x9c)
        strokeJoin = Paint.Join.ROUND
    }
    private val sigma = Paint(Paint.ANTI_ALIAS_FLAG).apply {
        style = Paint.Style.FILL
        color = Color.argb(0x30, 0x1a, 0x4f, 0x9c)
    }
    private val marker = Paint(Paint.ANTI_ALIAS_FLAG).apply {
        style = Paint.Style.FILL
        color = Color.BLACK
    }
    private val text = Paint(Paint.ANTI_ALIAS_FLAG).apply {
        color = Color.BLACK
        textSize = TypedValue.applyDimension(TypedValue.COMPLEX_UNIT_SP, 14f, context.resources.displayMetrics)
    }

    init {
        minimumHeight = context.dp(260f)
        contentDescription = "Path: nothing walked yet"
        importantForAccessibility = IMPORTANT_FOR_ACCESSIBILITY_YES
    }

    /** Shows [track]; [isFinished] labels the last point "End" instead of "Now". */
    fun show(track: List<TrackPoint>, isFinished: Boolean) {
        points = track
        finished = isFinished
        contentDescription = PathGeometry.describe(track, isFinished)
        invalidate()
    }

    override fun onMeasure(widthMeasureSpec: Int, heightMeasureSpec: Int) {
        val w = MeasureSpec.getSize(widthMeasureSpec)
        setMeasuredDimension(w, maxOf(minimumHeight, (w * 0.75).toInt()))
    }

    override fun onDraw(canvas: Canvas) {
        super.onDraw(canvas)
        canvas.drawColor(Color.WHITE)
        val margin = context.dp(24f).toFloat()
        val fit = PathGeometry.fit(points, (width - 2 * margin).toDouble(), (height - 2 * margin - text.textSize * 2).toDouble()) ?: run {
            canvas.drawText("No path yet", margin, height / 2f, text)
            return
        }
        fun x(e: Double) = (margin + (e - fit.minEastM) * fit.pxPerM).toFloat()
        fun y(n: Double) = (margin + text.textSize + (fit.maxNorthM - n) * fit.pxPerM).toFloat()

        // The union of the 1-sigma discs, filled once: overlapping discs do not darken each other.
        val band = Path()
        for (p in points) band.addCircle(x(p.eastM), y(p.northM), maxOf(1f, (p.sigmaM * fit.pxPerM).toFloat()), Path.Direction.CW)
        band.fillType = Path.FillType.WINDING
        canvas.drawPath(band, sigma)
        val path = Path()
        points.forEachIndexed { i, p -> if (i == 0) path.moveTo(x(p.eastM), y(p.northM)) else path.lineTo(x(p.eastM), y(p.northM)) }
        canvas.drawPath(path, line)

        val s = context.dp(6f).toFloat()
        val first = points.first()
        canvas.drawRect(x(first.eastM) - s, y(first.northM) - s, x(first.eastM) + s, y(first.northM) + s, marker)
        canvas.drawText("Start", x(first.eastM) + 1.5f * s, y(first.northM) + s, text)
        val last = points.last()
        val tri = Path().apply {
            moveTo(x(last.eastM), y(last.northM) - s * 1.3f)
            lineTo(x(last.eastM) - s, y(last.northM) + s)
            lineTo(x(last.eastM) + s, y(last.northM) + s)
            close()
        }
        canvas.drawPath(tri, marker)
        canvas.drawText(if (finished) "End" else "Now", x(last.eastM) + 1.5f * s, y(last.northM) - s, text)

        // Scale bar, bottom left.
        val barM = PathGeometry.scaleBarM(width / 3.0 / fit.pxPerM)
        val barPx = (barM * fit.pxPerM).toFloat()
        val by = height - margin / 2
        canvas.drawRect(margin, by - context.dp(3f), margin + barPx, by, marker)
        canvas.drawText(Format.metres(barM) + "  (shading: ±1σ)", margin, by - context.dp(6f), text)
        canvas.drawText("N ↑", width - margin * 2, margin + text.textSize, text)
    }
}
