"""Helpers shared by the measurement scripts: the machine line of a report and the built tools."""
import os
import platform
import sys


def machine():
    """One line naming the machine a figure was measured on."""
    model = ""
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    mem = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**30
    return f"{os.cpu_count()} cores, {model}, {mem:.0f} GiB, {platform.platform()}"


def built_tools(build, names, script):
    """Paths of the apps \a names in the build tree; exits with one line when one is missing."""
    paths = [os.path.join(build, "apps", n) for n in names]
    for exe in paths:
        if not os.access(exe, os.X_OK):
            sys.exit(f"{script}: {exe} not built (cmake --build {build})")
    return paths
