"""package.xml that rosdep resolves, and every import declared in exactly one install path.

Every key of package.xml must be one that was looked up in a ros/rosdistro snapshot
(rosdep/keys-verified.txt names the commit). Every third-party top-level import of
trc_monitor/ (found with ast) must be declared: as a rosdep key of package.xml, as the interface
package this repository builds (msg_defs/), or as a pip-only package of requirements-ros.txt;
the imports of test/ likewise, with test_depend and requirements-ros-test.txt.
"""
import ast
import re
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: import name -> rosdep key (python.yaml of ros/rosdistro) or pip project, said independently
#: of package.xml: the key's rule installs the package that provides this import.
IMPORT_TO_KEY = {
    'numpy': 'python3-numpy', 'scipy': 'python3-scipy', 'yaml': 'python3-yaml',
    'matplotlib': 'python3-matplotlib', 'numba': 'python3-numba',
    'rosbags': 'python3-rosbags-pip', 'pytest': 'python3-pytest',
    'hypothesis': 'python3-hypothesis', 'mcap_ros2': 'mcap-ros2-support',
    'duckdb': 'python-duckdb-pip',
}
#: import name -> pip project, for packages that have no rosdep key
IMPORT_TO_PIP = {'lz4': 'lz4', 'backports': 'backports.zstd', 'dask': 'dask',
                 'pyarrow': 'pyarrow', 'mcap': 'mcap', 'zstandard': 'zstandard'}
#: ROS packages imported under their own name (a rosdep key of the distribution)
ROS_PACKAGES = {'rclpy', 'std_msgs', 'sensor_msgs', 'nav_msgs', 'diagnostic_msgs',
                'rcl_interfaces', 'builtin_interfaces', 'rosgraph_msgs', 'lifecycle_msgs'}
#: Python 3.14 standard library, imported behind a version check (compression.zstd)
LATER_STDLIB = {'compression'}


def package_keys(path, tags=None):
    root = ET.parse(path).getroot()
    return {e.text.strip() for e in root
            if e.tag.endswith('depend') and (tags is None or e.tag in tags)}


def verified_keys():
    text = (ROOT / 'rosdep' / 'keys-verified.txt').read_text()
    assert re.search(r'commit [0-9a-f]{40}', text), 'the rosdistro commit is not recorded'
    return {line.split()[0] for line in text.splitlines() if line.strip()
            and not line.startswith('#')}


def pip_names(path):
    out = set()
    for line in path.read_text().splitlines():
        line = line.split('#')[0].strip()
        if line:
            out.add(re.split(r'[=<>;\[ ]', line)[0].lower())
    return out


def third_party_imports(folder, local):
    found = {}
    for path in sorted(folder.rglob('*.py')):
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            else:
                continue
            for name in names:
                top = name.split('.')[0]
                if top not in sys.stdlib_module_names and top not in local:
                    found.setdefault(top, path.relative_to(ROOT))
    return found


def msgs_package():
    return ET.parse(ROOT / 'msg_defs' / 'package.xml').getroot().findtext('name')


def declared(imports, keys, pips):
    missing = []
    for top, where in imports.items():
        if top in LATER_STDLIB or top == msgs_package():
            continue
        if top in ROS_PACKAGES:
            ok = top in keys
        elif top in IMPORT_TO_KEY:
            ok = IMPORT_TO_KEY[top] in keys
        else:
            ok = IMPORT_TO_PIP.get(top, top).lower() in pips
        if not ok:
            missing.append(f'{top} ({where})')
    return missing


def test_every_package_xml_key_was_verified_in_rosdistro():
    verified = verified_keys()
    for xml in (ROOT / 'package.xml', ROOT / 'msg_defs' / 'package.xml'):
        unknown = package_keys(xml) - verified
        assert not unknown, f'{xml.name}: keys not verified in rosdistro: {sorted(unknown)}'


def test_ament_python_is_not_a_key_and_the_layout_is_ament_cmake():
    root = ET.parse(ROOT / 'package.xml').getroot()
    assert 'ament_python' not in package_keys(ROOT / 'package.xml')
    assert root.find('export/build_type').text == 'ament_cmake'
    assert not root.findtext('maintainer').endswith('.invalid')
    assert '.invalid' not in root.find('maintainer').get('email')


def test_every_runtime_import_is_declared_once():
    imports = third_party_imports(ROOT / 'trc_monitor', {'trc_monitor'})
    assert 'rclpy' in imports and 'numpy' in imports     # the scan sees imports at all
    keys = package_keys(ROOT / 'package.xml', {'depend', 'exec_depend', 'buildtool_depend'})
    pips = pip_names(ROOT / 'requirements-ros.txt')
    assert declared(imports, keys, pips) == []
    # nothing pip-only that rosdep already provides, nothing declared twice
    assert not {IMPORT_TO_KEY[t] for t in imports if t in IMPORT_TO_KEY} & pips


def test_every_test_import_is_declared():
    # the helper modules of test/ (imported by name, pytest puts test/ on the path)
    local = {'trc_monitor'} | {p.stem for p in (ROOT / 'test').glob('*.py')}
    imports = third_party_imports(ROOT / 'test', local)
    keys = package_keys(ROOT / 'package.xml')
    pips = pip_names(ROOT / 'requirements-ros.txt') | pip_names(
        ROOT / 'requirements-ros-test.txt')
    assert declared(imports, keys, pips) == []


def test_runtime_code_does_not_import_test_only_packages():
    imports = third_party_imports(ROOT / 'trc_monitor', {'trc_monitor'})
    assert not {'mcap', 'mcap_ros2', 'hypothesis', 'duckdb', 'pytest'} & set(imports)
    (install_requires,) = [ast.literal_eval(kw.value) for node in ast.walk(ast.parse(
        (ROOT / 'setup.py').read_text())) if isinstance(node, ast.Call)
        for kw in node.keywords if kw.arg == 'install_requires']
    assert not {'mcap', 'mcap-ros2-support', 'hypothesis', 'duckdb', 'pytest'} & {
        re.split(r'[=<>;\[ ]', r)[0] for r in install_requires}


def test_pip_only_pins_match_the_venv_pins():
    def pins(path):
        return dict(re.match(r'([A-Za-z0-9_.\-]+)(?:\[[^\]]*\])?==([^\s;]+)', line).groups()
                    for line in path.read_text().splitlines()
                    if line.strip() and not line.startswith('#'))
    venv = pins(ROOT / 'requirements.txt')
    for name in ('requirements-ros.txt', 'requirements-ros-test.txt'):
        for project, version in pins(ROOT / name).items():
            assert venv.get(project) == version, f'{name}: {project}=={version}'
