// PLASYS Android demo: the thin Kotlin app over the Rust library (see README.md).
// Needs the Android SDK and NDK, Google's Maven and the Gradle plugin portal: none of them is
// reachable on the project's build machines, where android-demo/check.sh compiles and tests
// the same sources against Robolectric's android-all jar instead.
pluginManagement {
    repositories {
        google()
        mavenCentral()
        gradlePluginPortal()
    }
}

dependencyResolutionManagement {
    repositoriesMode.set(RepositoriesMode.FAIL_ON_PROJECT_REPOS)
    repositories {
        google()
        mavenCentral()
    }
}

rootProject.name = "plasys-android-demo"
include(":app")
