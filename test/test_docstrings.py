"""Every public class and function of the package has a docstring (an ast scan, no import).

Public: a module-level class or function, or a method of a public class, whose name does not
start with ``_``, in a module whose name does not start with ``_`` (``__init__.py`` counts as
public). Property setters and ``typing.overload`` stubs share the docstring of their getter or
implementation. Functions nested inside functions are not API and are not scanned.
"""
import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / 'trc_monitor'


def _exempt(node):
    for d in node.decorator_list:
        if isinstance(d, ast.Attribute) and d.attr in ('setter', 'deleter'):
            return True
        if isinstance(d, ast.Name) and d.id == 'overload':
            return True
    return False


def undocumented(source, where):
    """The public names of one module's source without a docstring, as ``where:line name``."""
    out = []

    def walk(body, prefix):
        for n in body:
            if not isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                continue
            if n.name.startswith('_') or _exempt(n):
                continue
            if ast.get_docstring(n) is None:
                out.append(f'{where}:{n.lineno} {prefix}{n.name}')
            if isinstance(n, ast.ClassDef):
                walk(n.body, f'{prefix}{n.name}.')

    walk(ast.parse(source).body, '')
    return out


def test_the_scan_finds_what_it_should():
    src = ('def f():\n    pass\n'
           'def _g():\n    pass\n'
           'class C:\n    """C."""\n    def m(self):\n        pass\n'
           '    def _p(self):\n        pass\n'
           '    @property\n    def x(self):\n        """x."""\n'
           '    @x.setter\n    def x(self, v):\n        pass\n'
           'class _Private:\n    def m(self):\n        pass\n'
           'def h():\n    """h."""\n    def inner():\n        pass\n')
    assert undocumented(src, 'm.py') == ['m.py:1 f', 'm.py:7 C.m']


def test_every_public_name_has_a_docstring():
    missing = []
    files = sorted(PACKAGE.rglob('*.py'))
    assert len(files) > 100
    for p in files:
        if p.name.startswith('_') and p.name != '__init__.py':
            continue
        if any(part.startswith('_') and part != '__init__.py'
               for part in p.relative_to(PACKAGE).parts[:-1]):
            continue
        missing += undocumented(p.read_text(encoding='utf-8'), str(p.relative_to(PACKAGE)))
    assert not missing, f'{len(missing)} public names without a docstring:\n' + '\n'.join(
        missing)
