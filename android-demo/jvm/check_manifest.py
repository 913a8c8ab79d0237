#!/usr/bin/env python3
"""Checks AndroidManifest.xml against the compiled app (no aapt2 here to do it):

- every Activity, Service, Provider and the Application named in it is a compiled class of the
  right kind's package (the class file exists in the app's or the state layer's classes);
- every runtime permission the permission flow (state/Permissions.kt) can ask for is declared;
- the recording service declares the foreground service types it starts with
  (connectedDevice|location) and their Android 14 permissions.

Usage: check_manifest.py MANIFEST PERMISSIONS_KT CLASSES_DIR...
"""
import os
import re
import sys
import xml.etree.ElementTree as ET

A = "{http://schemas.android.com/apk/res/android}"


def main() -> int:
    manifest, permissions_kt, *class_dirs = sys.argv[1:]
    namespace = "org.plasys.demo"  # = android.namespace in app/build.gradle.kts
    root = ET.parse(manifest).getroot()
    app = root.find("application")
    problems = []

    def class_exists(name: str) -> bool:
        fq = namespace + name if name.startswith(".") else name
        rel = fq.replace(".", os.sep) + ".class"
        return any(os.path.isfile(os.path.join(d, rel)) for d in class_dirs)

    components = [("application", app)] + [(c.tag, c) for c in app if c.tag in ("activity", "service", "provider", "receiver")]
    for tag, el in components:
        name = el.get(A + "name")
        if not name or not class_exists(name):
            problems.append(f"{tag} {name!r} is not a compiled class")
    print(f"manifest: {len(components)} components, all compiled" if not problems else "manifest: missing classes")

    declared = {p.get(A + "name") for p in root.findall("uses-permission")}
    asked = set(re.findall(r'"(android\.permission\.[A-Z_]+)"', open(permissions_kt, encoding="utf-8").read()))
    for p in sorted(asked - declared):
        problems.append(f"the permission flow asks for {p}, which the manifest does not declare")

    services = {s.get(A + "name"): s for s in app.findall("service")}
    rec = services.get(".service.RecordingService")
    types = set((rec.get(A + "foregroundServiceType") or "").split("|")) if rec is not None else set()
    if types != {"connectedDevice", "location"}:
        problems.append(f"RecordingService foregroundServiceType is {sorted(types)}, expected connectedDevice|location")
    for p in ("FOREGROUND_SERVICE", "FOREGROUND_SERVICE_CONNECTED_DEVICE", "FOREGROUND_SERVICE_LOCATION"):
        if "android.permission." + p not in declared:
            problems.append(f"android.permission.{p} is not declared")
    scan = [p for p in root.findall("uses-permission") if p.get(A + "name") == "android.permission.BLUETOOTH_SCAN"]
    if not scan or scan[0].get(A + "usesPermissionFlags") != "neverForLocation":
        problems.append("BLUETOOTH_SCAN must be declared neverForLocation (the flow does not ask location for scans on 12+)")

    for p in problems:
        print("manifest problem:", p)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
