package org.plasys.demo.state

import kotlin.math.floor
import kotlin.math.hypot
import kotlin.math.log10
import kotlin.math.pow

/** How a path in local metres is fitted to a drawing and described in words (no android.*). */
object PathGeometry {
    /** The drawing's scale and origin. */
    data class Fit(val minEastM: Double, val maxNorthM: Double, val pxPerM: Double)

    /**
     * Equal-scale fit of [points] (with their 1-sigma discs) into [widthPx] x [heightPx]; null
     * when there is nothing to draw. A path shorter than 2 m is drawn at 2 m so that a standing
     * walker is not magnified into noise.
     */
    fun fit(points: List<TrackPoint>, widthPx: Double, heightPx: Double): Fit? {
        if (points.isEmpty() || widthPx <= 0 || heightPx <= 0) return null
        var minE = Double.POSITIVE_INFINITY
        var maxE = Double.NEGATIVE_INFINITY
        var minN = Double.POSITIVE_INFINITY
        var maxN = Double.NEGATIVE_INFINITY
        for (p in points) {
            minE = minOf(minE, p.eastM - p.sigmaM)
            maxE = maxOf(maxE, p.eastM + p.sigmaM)
            minN = minOf(minN, p.northM - p.sigmaM)
            maxN = maxOf(maxN, p.northM + p.sigmaM)
        }
        val spanE = maxOf(maxE - minE, MIN_SPAN_M)
        val spanN = maxOf(maxN - minN, MIN_SPAN_M)
        val scale = minOf(widthPx / spanE, heightPx / spanN)
        // Centre the path in the drawing.
        val cE = (minE + maxE) / 2
        val cN = (minN + maxN) / 2
        return Fit(cE - widthPx / scale / 2, cN + heightPx / scale / 2, scale)
    }

    /** A round scale bar length (1, 2 or 5 x 10^k m) no longer than [maxM]. */
    fun scaleBarM(maxM: Double): Double {
        if (!(maxM > 0)) return 1.0
        val k = 10.0.pow(floor(log10(maxM)))
        return listOf(5.0, 2.0, 1.0).map { it * k }.first { it <= maxM }
    }

    /** The path in words (the drawing's content description). */
    fun describe(points: List<TrackPoint>, finished: Boolean): String {
        if (points.isEmpty()) return "Path: nothing walked yet"
        val last = points.last()
        val fromStart = hypot(last.eastM - points.first().eastM, last.northM - points.first().northM)
        val where = if (finished) "ends" else "now"
        return "Path drawn from the start: $where ${Format.metres(fromStart)} from the start, " +
            "uncertainty ±${Format.metres(last.sigmaM)} at the ${if (finished) "end" else "newest point"}"
    }

    private const val MIN_SPAN_M = 2.0
}
