"""``ros2 pkg executables|list|prefix``: the packages of the ament index (AMENT_PREFIX_PATH).

As ros2pkg/verb/*.py (ros2cli 0.32): a package is a ``packages`` resource of the index; its
executables are the executable files under ``<prefix>/lib/<package>`` (folders starting with
``.`` skipped), printed as ``<package> <file name>`` lines sorted by path.
"""

import os

from ament_index_python import (
    PackageNotFoundError,
    get_package_prefix,
    get_package_share_directory,
    get_packages_with_prefixes,
)

from qc_ros2cli.cli import CliError, add_verbs

# ros2pkg/verb/prefix.py's PACKAGE_NOT_FOUND
_PACKAGE_NOT_FOUND = 'Package not found'


def register(commands):
    """Add ``pkg`` and its verbs to the ``ros2`` sub-command parsers."""
    parser = commands.add_parser(
        'pkg', help='Various package related sub-commands',
        description='Various package related sub-commands')
    verbs = add_verbs(parser)

    executables = verbs.add_parser(
        'executables', help='Output a list of package specific executables',
        description='Output a list of package specific executables')
    executables.add_argument('package_name', nargs='?', help='The package name')
    executables.add_argument(
        '--full-path', action='store_true', help='Show full path of each executable')
    executables.set_defaults(func=executables_verb)

    list_ = verbs.add_parser(
        'list', help='Output a list of available packages',
        description='Output a list of available packages')
    list_.set_defaults(func=list_verb)

    prefix = verbs.add_parser(
        'prefix', help='Output the prefix path of a package',
        description='Output the prefix path of a package')
    prefix.add_argument('package_name', help='The package name')
    prefix.add_argument(
        '--share', action='store_true', help='Show share directory for the package')
    prefix.set_defaults(func=prefix_verb)


def executables_verb(args):
    """Print the executables of one package, or of every package (packages sorted)."""
    if args.package_name is None:
        packages = sorted(get_packages_with_prefixes())
    else:
        packages = [args.package_name]
    for package in packages:
        prefix = prefix_path(package)
        if prefix is None:
            raise CliError(f"Package '{package}' not found")
        for path in sorted(executable_paths(prefix, package)):
            print(path if args.full_path else f'{package} {os.path.basename(path)}')
    return 0


def list_verb(args):
    """Print every package name of the index, sorted."""
    for package in sorted(get_packages_with_prefixes()):
        print(package)
    return 0


def prefix_verb(args):
    """Print the package's install prefix (``--share``: its share directory)."""
    if prefix_path(args.package_name) is None:
        raise CliError(_PACKAGE_NOT_FOUND)
    if args.share:
        print(get_package_share_directory(args.package_name))
    else:
        print(prefix_path(args.package_name))
    return 0


def prefix_path(package):
    """The install prefix of ``package``; None if unknown or not a valid package name."""
    try:
        return get_package_prefix(package)
    except (PackageNotFoundError, ValueError):
        return None


def executable_paths(prefix, package):
    """The executable files under ``<prefix>/lib/<package>`` (hidden folders skipped)."""
    paths = []
    for dirpath, dirnames, filenames in os.walk(os.path.join(prefix, 'lib', package)):
        dirnames[:] = sorted(d for d in dirnames if not d.startswith('.'))
        paths.extend(path for path in (os.path.join(dirpath, f) for f in filenames)
                     if os.access(path, os.X_OK))
    return paths
