# Release builds shrink the app; these classes are reached from native code by name and must
# keep their names and members.

# btleplug's Android side: the Rust library calls these classes and methods through JNI.
-keep class com.nonpolynomial.** { *; }
-keep class io.github.gedgygedgy.** { *; }

# JNA: the UniFFI bindings load the Rust library through it, and it reflects on Structure
# fields and Callback interfaces.
-keep class com.sun.jna.** { *; }
-keep class * implements com.sun.jna.** { *; }
-keepclassmembers class * extends com.sun.jna.** { public *; }
-dontwarn java.awt.**

# The generated bindings (UniFFI): callback interfaces and structures used by JNA by reflection.
-keep class org.plasys.mobile.** { *; }
# The JNI init function's class (Java_org_plasys_mobile_PlasysAndroid_nativeInit).
-keepclasseswithmembernames class * { native <methods>; }
