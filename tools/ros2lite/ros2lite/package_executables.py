"""Packages and their executables in the ament index (colcon install layout).

An executable of package PKG is an executable file under ``<prefix>/lib/PKG/``, where
``<prefix>`` is ``ament_index_python.get_package_prefix(PKG)``; that is where colcon
installs ``ros2_ws/install/PKG/lib/PKG/EXE``.
"""

import os

from ament_index_python import PackageNotFoundError, get_package_prefix, get_packages_with_prefixes


class PackageNotFound(LookupError):
    def __init__(self, package_name):
        super().__init__(f"Package '{package_name}' not found")
        self.package_name = package_name


class MultipleExecutables(LookupError):
    def __init__(self, paths):
        super().__init__('Multiple executables found:' + ''.join(f'\n- {p}' for p in paths))
        self.paths = paths


def package_prefix(package_name):
    try:
        return get_package_prefix(package_name)
    except (PackageNotFoundError, ValueError) as exc:
        raise PackageNotFound(package_name) from exc


def all_packages():
    """Sorted mapping package name -> prefix."""
    return dict(sorted(get_packages_with_prefixes().items()))


def executable_paths(package_name):
    """All executable files below <prefix>/lib/<package> (hidden directories skipped)."""
    base = os.path.join(package_prefix(package_name), 'lib', package_name)
    paths = []
    for dirpath, dirnames, filenames in os.walk(base):
        dirnames[:] = sorted(d for d in dirnames if not d.startswith('.'))
        for filename in sorted(filenames):
            path = os.path.join(dirpath, filename)
            if os.path.isfile(path) and os.access(path, os.X_OK):
                paths.append(path)
    return paths


def find_executable(package_name, executable_name):
    """Path of the named executable, or None; MultipleExecutables if it is ambiguous."""
    matches = [p for p in executable_paths(package_name)
               if os.path.basename(p) == executable_name]
    if len(matches) > 1:
        raise MultipleExecutables(matches)
    return matches[0] if matches else None
