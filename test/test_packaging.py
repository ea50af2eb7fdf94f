# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Packaging checks: package.xml, setup.py/setup.cfg, a real colcon build, the Fast DDS profile.

The colcon build (about 10 s for this one ament_python package) runs once per module through
the ``colcon_install`` fixture; every install-tree check shares it.
"""
import importlib.metadata
import os
import re
import shutil
import subprocess
import sys
import textwrap
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PKG = 'escvs_ros'

EXEC_DEPENDS = [
    'rclpy', 'std_msgs', 'geometry_msgs', 'sensor_msgs', 'nav_msgs', 'std_srvs',
    'diagnostic_msgs', 'rosgraph_msgs', 'builtin_interfaces', 'rcl_interfaces',
    'python3-numpy', 'python3-numba', 'python3-matplotlib', 'python3-yaml',
]
TEST_DEPENDS = ['python3-pytest', 'python3-hypothesis', 'python3-scipy']

# console_scripts of setup.py: name -> entry point
CONSOLE_SCRIPTS = {
    'controller': 'escvs_ros.nodes.controller:main',
    'delay_injector': 'escvs_ros.nodes.delay_injector:main',
    'noise_injector': 'escvs_ros.nodes.noise_injector:main',
    'fault_injector': 'escvs_ros.nodes.fault_injector:main',
    'recorder': 'escvs_ros.nodes.recorder:main',
    'objective': 'escvs_ros.nodes.objective:main',
    'lifecycle_controller': 'escvs_ros.nodes.controller_lifecycle:main',
    'satellite_sim': 'plant_sims.nodes:satellite_main',
    'quadcopter_sim': 'plant_sims.nodes:quadcopter_main',
    'unicycle_sim': 'plant_sims.nodes:unicycle_main',
    'mujoco_sim': 'plant_sims.nodes:mujoco_main',
    'escvs-sim': 'escvs_ros.cli.sim:main',
    'escvs-run': 'escvs_ros.cli.run:main',
    'escvs-analyze': 'escvs_ros.cli.analyze:main',
    'escvs-sweep': 'escvs_ros.cli.sweep:main',
    'escvs-tune': 'escvs_ros.cli.tune:main',
    'escvs-verify': 'escvs_ros.cli.verify:main',
}

# What the colcon workspace gets: the package source as it would be checked out in src/.
SOURCE_ITEMS = ['package.xml', 'setup.py', 'setup.cfg', 'resource', 'escvs_ros', 'plant_sims',
                'config', 'launch']
PY_PACKAGES = ['escvs_ros', 'plant_sims']


def _ros_env(**extra):
    """Environment for ROS processes started by these tests: loopback only, own log dir."""
    env = dict(os.environ)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env.setdefault('ROS_DOMAIN_ID', '57')
    env['AMENT_PREFIX_PATH'] = sys.prefix
    env['PATH'] = str(Path(sys.executable).parent) + os.pathsep + env.get('PATH', '')
    env['PYTHONUNBUFFERED'] = '1'
    env.update(extra)
    return env


def _source_data_files():
    """Files setup.py must install under share/escvs_ros (relative to that folder)."""
    files = sorted(ROOT.glob('config/*.yaml')) + sorted(ROOT.glob('config/*.xml'))
    files += sorted(ROOT.glob('config/regions/*.yaml'))
    files += sorted(ROOT.glob('launch/*.launch.py'))
    return [p.relative_to(ROOT) for p in files]


def _source_modules():
    """Every .py file of the Python packages, relative to the repo root."""
    mods = []
    for pkg in PY_PACKAGES:
        for p in sorted((ROOT / pkg).rglob('*.py')):
            if '__pycache__' not in p.parts:
                mods.append(p.relative_to(ROOT))
    return mods


# ---------------------------------------------------------------- package.xml / setup files --

def test_package_xml_manifest():
    root = ET.parse(ROOT / 'package.xml').getroot()
    assert root.tag == 'package'
    assert root.get('format') == '3'
    assert root.findtext('name') == PKG
    assert root.findtext('version') == '0.1.0'
    assert 'extremum seeking' in ' '.join(root.findtext('description').split()).lower()
    maint = root.find('maintainer')
    assert maint.text.strip() == 'escvs_ros developers'
    assert maint.get('email') == 'escvs@example.com'
    assert root.findtext('license') == 'Apache-2.0'
    assert root.findtext('export/build_type') == 'ament_python'
    exec_deps = [e.text for e in root.findall('exec_depend')]
    test_deps = [e.text for e in root.findall('test_depend')]
    for dep in EXEC_DEPENDS:
        assert dep in exec_deps, dep
    for dep in TEST_DEPENDS:
        assert dep in test_deps, dep
    assert len(set(exec_deps)) == len(exec_deps), 'duplicate exec_depend'


def test_package_xml_is_valid_for_catkin_pkg():
    # catkin_pkg is the parser colcon-ros and rosdep use; it validates the manifest.
    from catkin_pkg.package import parse_package
    pkg = parse_package(str(ROOT / 'package.xml'))
    assert pkg.name == PKG
    assert pkg.package_format == 3
    assert pkg.get_build_type() == 'ament_python'
    assert set(EXEC_DEPENDS) <= {d.name for d in pkg.exec_depends}


def test_rosbags_declared_for_pip():
    # rosbags has no rosdep key (see the comment in package.xml): it must come from pip.
    reqs = (ROOT / 'requirements.txt').read_text()
    assert re.search(r'^rosbags==', reqs, re.M)


def test_setup_cfg_script_dirs():
    import configparser
    cfg = configparser.ConfigParser()
    cfg.read(ROOT / 'setup.cfg')
    assert cfg['develop']['script_dir'] == '$base/lib/escvs_ros'
    assert cfg['install']['install_scripts'] == '$base/lib/escvs_ros'


def test_resource_marker_is_empty():
    marker = ROOT / 'resource' / PKG
    assert marker.is_file()
    assert marker.stat().st_size == 0


def test_makefile_executables_match_setup():
    text = (ROOT / 'Makefile').read_text()
    m = re.search(r'^EXECUTABLES\s*:?=((?:.*\\\n)*.*)$', text, re.M)
    assert m, 'EXECUTABLES not found in Makefile'
    names = m.group(1).replace('\\\n', ' ').split()
    assert sorted(names) == sorted(CONSOLE_SCRIPTS)


def test_python_packages_are_regular_packages():
    # find_packages() silently skips a folder without __init__.py: its modules would be
    # missing from every install (colcon and pip alike).
    missing = []
    for pkg in PY_PACKAGES:
        for d in [ROOT / pkg] + [p for p in (ROOT / pkg).rglob('*') if p.is_dir()]:
            if d.name == '__pycache__':
                continue
            if any(d.glob('*.py')) and not (d / '__init__.py').exists():
                missing.append(str(d.relative_to(ROOT)))
    assert not missing, f'folders with modules but no __init__.py: {missing}'


def test_setuptools_below_80():
    # colcon-core's setup.py-based builds need setuptools<80.
    major = int(importlib.metadata.version('setuptools').split('.')[0])
    assert major < 80


# --------------------------------------------------------------------------- colcon build --

def _copy_source(dst):
    ignore = shutil.ignore_patterns('__pycache__', '*.egg-info', '*.pyc')
    for item in SOURCE_ITEMS:
        src = ROOT / item
        if src.is_dir():
            shutil.copytree(src, dst / item, ignore=ignore)
        elif src.is_file():
            shutil.copy2(src, dst / item)


def _colcon_build(ws, *extra_args):
    colcon = shutil.which('colcon', path=str(Path(sys.executable).parent)) or 'colcon'
    env = _ros_env(COLCON_HOME=str(ws / '.colcon'), PYTHONDONTWRITEBYTECODE='1')
    for var in ('COLCON_PREFIX_PATH', 'CMAKE_PREFIX_PATH', 'COLCON_DEFAULTS_FILE'):
        env.pop(var, None)
    cmd = [colcon, 'build', '--base-paths', 'src', *extra_args]
    t0 = time.monotonic()
    proc = subprocess.run(cmd, cwd=ws, env=env, stdout=subprocess.PIPE,
                          stderr=subprocess.STDOUT, text=True, timeout=600)
    elapsed = time.monotonic() - t0
    assert proc.returncode == 0, (
        f'{" ".join(cmd)} exited {proc.returncode} after {elapsed:.1f} s:\n{proc.stdout}')
    return ws / 'install'


def _workspace(tmp_path_factory, name):
    ws = tmp_path_factory.mktemp(name)
    pkg_src = ws / 'src' / PKG
    pkg_src.mkdir(parents=True)
    _copy_source(pkg_src)
    return ws


@pytest.fixture(scope='module')
def colcon_install(tmp_path_factory):
    """`colcon build` of a copy of this package; returns the workspace's install/ folder."""
    return _colcon_build(_workspace(tmp_path_factory, 'colcon_ws'))


@pytest.fixture(scope='module')
def colcon_symlink_install(tmp_path_factory):
    """`colcon build --symlink-install` (setup.py develop path, uses setup.cfg [develop])."""
    return _colcon_build(_workspace(tmp_path_factory, 'colcon_ws_symlink'), '--symlink-install')


def test_colcon_install_share(colcon_install):
    prefix = colcon_install / PKG
    assert (prefix / 'share' / PKG / 'package.xml').is_file()
    marker = prefix / 'share' / 'ament_index' / 'resource_index' / 'packages' / PKG
    assert marker.is_file()
    # every config/launch file present in the source (config/quad.yaml once it exists)
    for rel in _source_data_files():
        assert (prefix / 'share' / PKG / rel).is_file(), rel
    assert (prefix / 'share' / PKG / 'config' / 'fastdds_profile.xml').is_file()


def test_colcon_install_executables(colcon_install):
    libexec = colcon_install / PKG / 'lib' / PKG
    assert (libexec / 'controller').is_file()
    assert os.access(libexec / 'controller', os.X_OK)
    found = sorted(p.name for p in libexec.iterdir())
    assert found == sorted(CONSOLE_SCRIPTS)
    for name in CONSOLE_SCRIPTS:
        exe = libexec / name
        assert os.access(exe, os.X_OK), name
        shebang = exe.read_text().splitlines()[0]
        # the scripts must run with the interpreter that has rclpy (the venv's)
        assert shebang.startswith('#!'), name
        interp = shebang[2:].strip().split()[0]
        assert Path(interp).resolve() == Path(sys.executable).resolve(), shebang
    # ament_python puts nothing in bin/ (ros2 run / launch_ros look in lib/<pkg>)
    assert not (colcon_install / PKG / 'bin').exists()


def test_colcon_install_entry_points(colcon_install):
    eps = list((colcon_install / PKG / 'lib').glob('python3*/site-packages/*.egg-info/'
                                                   'entry_points.txt'))
    assert len(eps) == 1, eps
    text = eps[0].read_text()
    for name, target in CONSOLE_SCRIPTS.items():
        assert re.search(rf'^{re.escape(name)}\s*=\s*{re.escape(target)}\s*$', text, re.M), name


def test_colcon_install_python_modules(colcon_install):
    sites = list((colcon_install / PKG / 'lib').glob('python3*/site-packages'))
    assert len(sites) == 1, sites
    missing = [str(rel) for rel in _source_modules() if not (sites[0] / rel).is_file()]
    assert not missing, f'modules not installed by colcon: {missing}'
    assert not (sites[0] / 'test').exists()


def test_colcon_symlink_install(colcon_symlink_install):
    prefix = colcon_symlink_install / PKG
    libexec = prefix / 'lib' / PKG
    assert sorted(p.name for p in libexec.iterdir()) == sorted(CONSOLE_SCRIPTS)
    assert all(os.access(libexec / name, os.X_OK) for name in CONSOLE_SCRIPTS)
    assert (prefix / 'share' / PKG / 'package.xml').is_file()
    for rel in _source_data_files():
        assert (prefix / 'share' / PKG / rel).is_file(), rel


def test_colcon_setup_scripts(colcon_install):
    assert (colcon_install / 'setup.bash').is_file()
    assert (colcon_install / PKG / 'share' / PKG / 'package.bash').is_file()


# ------------------------------------------------------------------------ Fast DDS profile --

PROFILE = ROOT / 'config' / 'fastdds_profile.xml'
NS = {'d': 'http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles'}


def _duration_ns(elem):
    sec = int(elem.findtext('d:sec', '0', NS))
    nsec = int(elem.findtext('d:nanosec', '0', NS))
    return sec * 1_000_000_000 + nsec


def test_fastdds_profile_values():
    root = ET.parse(PROFILE).getroot()
    parts = root.findall('d:profiles/d:participant', NS)
    defaults = [p for p in parts if p.get('is_default_profile') == 'true']
    assert len(defaults) == 1
    disc = defaults[0].find('d:rtps/d:builtin/d:discovery_config', NS)
    assert _duration_ns(disc.find('d:leaseAnnouncement', NS)) == 250_000_000
    init = disc.find('d:initialAnnouncements', NS)
    assert int(init.findtext('d:count', None, NS)) == 10
    assert _duration_ns(init.find('d:period', NS)) == 50_000_000
    # transports are left to rmw (LOCALHOST range + shared memory)
    for tag in ('userTransports', 'useBuiltinTransports', 'builtinTransports'):
        assert defaults[0].find(f'd:rtps/d:{tag}', NS) is None, tag
    assert root.find('d:profiles/d:transport_descriptors', NS) is None


_SUB = textwrap.dedent('''
    import sys, time, rclpy
    from std_msgs.msg import Float64
    rclpy.init()
    node = rclpy.create_node('pkgtest_sub')
    got = []
    node.create_subscription(Float64, sys.argv[1], lambda m: got.append(m.data), 10)
    print('ready', flush=True)
    t0 = time.monotonic()
    while not got and time.monotonic() - t0 < 15.0:
        rclpy.spin_once(node, timeout_sec=0.05)
    print('received' if got else 'nothing', flush=True)
    node.destroy_node()
    rclpy.shutdown()
    sys.exit(0 if got else 1)
''')
_PUB = textwrap.dedent('''
    import sys, time, rclpy
    from std_msgs.msg import Float64
    rclpy.init()
    node = rclpy.create_node('pkgtest_pub')
    pub = node.create_publisher(Float64, sys.argv[1], 10)
    t0 = time.monotonic()
    matched_at = None
    # publish until the subscriber has been matched for 1 s (or give up after the limit)
    while time.monotonic() - t0 < float(sys.argv[2]):
        if matched_at is None and pub.get_subscription_count() > 0:
            matched_at = time.monotonic()
        if matched_at is not None and time.monotonic() - matched_at > 1.0:
            break
        pub.publish(Float64(data=1.0))
        rclpy.spin_once(node, timeout_sec=0.02)
    print('matched' if matched_at is not None else 'unmatched', flush=True)
    node.destroy_node()
    rclpy.shutdown()
    sys.exit(0 if matched_at is not None else 1)
''')


def test_fastdds_profile_loads_and_processes_discover(tmp_path):
    """Two rclpy processes with the profile: no XML parser error, and they discover."""
    env = _ros_env(FASTRTPS_DEFAULT_PROFILES_FILE=str(PROFILE),
                   ROS_LOG_DIR=os.environ.get('ROS_LOG_DIR', str(tmp_path / 'ros_log')))
    topic = f'pkgtest_{os.getpid()}'
    sub = subprocess.Popen([sys.executable, '-c', _SUB, topic], env=env, text=True,
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    pub = None
    try:
        assert sub.stdout.readline().strip() == 'ready'
        pub = subprocess.Popen([sys.executable, '-c', _PUB, topic, '15'], env=env, text=True,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        sub_out, sub_err = sub.communicate(timeout=30)
        pub_out, pub_err = pub.communicate(timeout=30)
    finally:
        for p in (sub, pub):
            if p is not None and p.poll() is None:
                p.terminate()
                p.wait(timeout=10)
    assert 'XMLPARSER' not in sub_err + pub_err, sub_err + pub_err
    assert sub.returncode == 0 and sub_out.split() == ['received'], (sub_out, sub_err)
    assert pub.returncode == 0 and pub_out.split() == ['matched'], (pub_out, pub_err)
