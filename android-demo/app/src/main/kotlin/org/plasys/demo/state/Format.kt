package org.plasys.demo.state

import java.time.Instant
import java.time.ZoneId
import java.time.format.DateTimeFormatter
import java.util.Locale
import kotlin.math.roundToLong

/** How numbers read on screen (one place, so every screen and the notification agree). */
object Format {
    /** "850 m", "1.24 km". */
    fun metres(m: Double): String = when {
        m < 1000.0 -> String.format(Locale.ROOT, if (m < 10.0) "%.1f m" else "%.0f m", m)
        else -> String.format(Locale.ROOT, "%.2f km", m / 1000.0)
    }

    /** "4:05" (minutes:seconds) or "1:02:03". */
    fun duration(s: Double): String {
        val total = s.coerceAtLeast(0.0).roundToLong()
        val h = total / 3600
        val m = (total % 3600) / 60
        val sec = total % 60
        return if (h > 0) String.format(Locale.ROOT, "%d:%02d:%02d", h, m, sec)
        else String.format(Locale.ROOT, "%d:%02d", m, sec)
    }

    /** "12:30 /km", or "–" when unknown. */
    fun pace(sPerKm: Double?): String = sPerKm?.let { duration(it) + " /km" } ?: "–"

    /** A trip's start in the phone's zone, "2026-12-15 14:03". */
    fun date(unixS: Double, zone: ZoneId = ZoneId.systemDefault()): String =
        DateTimeFormatter.ofPattern("yyyy-MM-dd HH:mm", Locale.ROOT)
            .format(Instant.ofEpochMilli((unixS * 1000).roundToLong()).atZone(zone))
}
