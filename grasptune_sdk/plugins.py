"""Plugin discovery through pluggy entry points, and the component :class:`Registry`.

``get_plugin_manager()`` builds a fresh manager on every call (no module-level singleton): specs,
then every module in the ``grasptune`` entry-point group (the built-ins are listed there too),
then ``check_pending()``. A plugin that fails to load raises :class:`PluginError` naming its
distribution.
"""

from __future__ import annotations

import importlib.util
from dataclasses import dataclass
from typing import Any, Iterable

import pluggy

from . import hookspecs
from .component_options import as_kwargs, build_options, options_type, resources_of
from .errors import PluginError

KINDS = ("proposal", "tactile", "arm", "gripper", "camera", "policy")


@dataclass(frozen=True)
class ComponentInfo:
    """One registered component: what ``grasptune plugins`` prints."""

    name: str
    kind: str
    distribution: str
    available: bool
    missing: tuple[str, ...]
    summary: str
    cls: type

    def to_json(self) -> dict[str, Any]:
        return {"name": self.name, "kind": self.kind, "distribution": self.distribution, "available": self.available,
                "missing": list(self.missing), "summary": self.summary}


def _missing_modules(cls: type) -> tuple[str, ...]:
    missing = []
    for module in getattr(cls, "requires", ()):
        try:
            found = importlib.util.find_spec(module) is not None
        except (ImportError, ValueError):
            found = False
        if not found:
            missing.append(module)
    return tuple(missing)


class Registry:
    """Component classes by kind and name. Built per plugin manager, never global.

    :meth:`make` is the one way a component is built: ``make(kind, name, options, **resources)``.
    ``plugin_manager`` is the manager the registry was built from (its observer hooks are the ones the
    episodes built from this registry report to).
    """

    def __init__(self, plugin_manager: pluggy.PluginManager | None = None) -> None:
        self._items: dict[tuple[str, str], ComponentInfo] = {}
        self._distribution = "unknown"
        self.plugin_manager = plugin_manager

    def add(self, kind: str, cls: type) -> None:
        """Register ``cls`` (which carries ``cls.name``) as a component of ``kind``."""
        if kind not in KINDS:
            raise PluginError(f"unknown component kind {kind!r} from {self._distribution}; kinds are {', '.join(KINDS)}")
        name = getattr(cls, "name", None)
        if not isinstance(name, str) or not name:
            raise PluginError(f"{cls!r} from {self._distribution} has no 'name' attribute")
        key = (kind, name)
        if key in self._items and self._items[key].cls is not cls:
            prev = self._items[key].distribution
            raise PluginError(f"{kind} {name!r} is registered twice: by {prev} and by {self._distribution}")
        missing = _missing_modules(cls)
        doc = (cls.__doc__ or "").strip().splitlines()
        self._items[key] = ComponentInfo(name, kind, self._distribution, not missing, missing, doc[0] if doc else "", cls)

    def get(self, kind: str, name: str) -> type:
        """The class registered as ``kind`` ``name``; a clear error listing the choices otherwise."""
        info = self._items.get((kind, name))
        if info is None:
            choices = ", ".join(sorted(self.names(kind))) or "none"
            raise PluginError(f"no {kind} named {name!r}; registered: {choices}")
        if not info.available:
            raise PluginError(
                f"{kind} {name!r} (from {info.distribution}) needs {', '.join(info.missing)}, which is not installed"
            )
        return info.cls

    def options(self, kind: str, name: str) -> type:
        """The frozen options dataclass of ``kind`` ``name`` (:mod:`grasptune_sdk.component_options`)."""
        return options_type(self.get(kind, name))

    def make(self, kind: str, name: str, options: Any = None, **resources: Any) -> Any:
        """Build ``kind`` ``name`` from ``options`` (its ``Options`` instance, a mapping of its fields, or None
        for the defaults) and the live ``resources`` it declares (``cls.resources``: e.g. ``world``, ``gripper``).

        Bad options raise :class:`~grasptune_sdk.errors.InvalidInputError` naming the option.
        """
        cls = self.get(kind, name)
        opts = build_options(options_type(cls), options, f"{kind} {name}")
        extra = [r for r in resources if r not in resources_of(cls)]
        if extra:
            raise PluginError(f"{kind} {name!r} takes no {extra[0]!r}; its resources: "
                              f"{', '.join(resources_of(cls)) or 'none'}")
        return cls(**resources, **as_kwargs(opts))

    def names(self, kind: str) -> list[str]:
        return [n for (k, n) in self._items if k == kind]

    def components(self) -> list[ComponentInfo]:
        return sorted(self._items.values(), key=lambda c: (KINDS.index(c.kind), c.name))


def get_plugin_manager(extra_plugins: Iterable[Any] = ()) -> pluggy.PluginManager:
    """A fresh manager: specs, entry points, then ``extra_plugins`` (e.g. a test's own), then checks."""
    pm = pluggy.PluginManager(hookspecs.PROJECT)
    pm.add_hookspecs(hookspecs)
    try:
        pm.load_setuptools_entrypoints(hookspecs.PROJECT)
    except Exception as exc:  # a broken third-party plugin must fail loudly, with its name
        raise PluginError(f"a 'grasptune' entry-point plugin failed to load: {exc!r}") from exc
    for plugin in extra_plugins:
        pm.register(plugin)
    pm.check_pending()
    return pm


def _distribution_of(pm: pluggy.PluginManager, plugin: object) -> str:
    for plug, dist in pm.list_plugin_distinfo():
        if plug is plugin:
            return f"{dist.project_name} {dist.version}"
    return getattr(plugin, "__name__", type(plugin).__name__)


def build_registry(pm: pluggy.PluginManager | None = None) -> Registry:
    """Call every plugin's ``grasptune_register`` in turn, recording which distribution added what."""
    pm = pm or get_plugin_manager()
    registry = Registry(pm)
    for impl in pm.hook.grasptune_register.get_hookimpls():
        registry._distribution = _distribution_of(pm, impl.plugin)
        try:
            impl.function(registry=registry)
        except PluginError:
            raise
        except Exception as exc:
            raise PluginError(f"plugin {registry._distribution} failed in grasptune_register: {exc!r}") from exc
    return registry
