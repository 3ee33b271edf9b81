"""The model directives a robot description may give, checked before Drake sees them.

Drake's ``ProcessModelDirectives`` aborts the process on some malformed directives (a weld whose
child model was not added), so each entry is checked here first, naming the entry.
"""

from arplace_drake.config import is_name
from arplace_drake.errors import ConfigError, shown

# The kinds of model directive a description may give (Drake's ModelDirective members it uses).
DIRECTIVE_KINDS = ("add_model", "add_weld", "add_frame")


def check_directives(directives: list) -> None:
    """Refuses directives of kinds the robot cannot use, or without the fields each kind needs, naming the entry."""
    names = []
    for k, d in enumerate(directives):
        here = f"directives[{k}]"
        if not isinstance(d, dict) or len(d) != 1 or next(iter(d)) not in DIRECTIVE_KINDS:
            raise ConfigError(
                f"{here} must be one of {', '.join(DIRECTIVE_KINDS)} (a mapping with one key), not {shown(d)}"
            )
        kind, body = next(iter(d.items()))
        need = {"add_model": ("name", "file"), "add_weld": ("parent", "child"), "add_frame": ("name", "X_PF")}[kind]
        if not isinstance(body, dict) or any(not body.get(f) for f in need):
            raise ConfigError(f"{here}.{kind} needs {' and '.join(need)}, not {shown(body)}")
        if kind == "add_model":
            if not is_name(body["name"]) or body["name"] in names:
                raise ConfigError(
                    f"{here}.add_model.name must be a unique name (letters, digits, '_', '-'), "
                    f"not {shown(body['name'])}"
                )
            if not isinstance(body["file"], str):
                raise ConfigError(f"{here}.add_model.file must be a URL or a path, not {shown(body['file'])}")
            names.append(body["name"])
        if kind == "add_weld":
            for end in ("parent", "child"):
                text = body[end]
                scoped = isinstance(text, str) and ("::" in text or (end == "parent" and text == "world"))
                if not scoped:
                    raise ConfigError(f"{here}.add_weld.{end} must be '<model name>::<frame>', not {shown(body[end])}")
            # Drake aborts the process on a weld whose child model these directives did not add.
            if body["child"].split("::")[0] not in names:
                raise ConfigError(
                    f"{here}.add_weld.child {shown(body['child'])} names no model added before it "
                    f"(added: {', '.join(names)})"
                )
    if directives and "add_model" not in directives[0]:
        raise ConfigError("directives[0] must add_model the robot's first model (its base)")


def directives_below(directives: list, model: str, files: dict) -> list:
    """The directives of ``model`` and of the models welded below it (a hand in its own file).

    What an arm's plant on its own needs when its TCP lies beyond its file: ``add_model`` of the
    arm's model and of every model welded (directly or not) to it, with ``files`` (name -> URL or
    absolute path) in place of the description's relative paths, the welds between them, and
    the ``add_frame`` directives on their frames. Empty when no model is welded below ``model``:
    its file alone is the arm.
    """
    scope = {model}
    grew = True
    while grew:
        grew = False
        for d in directives:
            w = d.get("add_weld")
            if w and w["parent"].split("::")[0] in scope and w["child"].split("::")[0] not in scope:
                scope.add(w["child"].split("::")[0])
                grew = True
    if scope == {model}:
        return []
    out = []
    for d in directives:
        kind, body = next(iter(d.items()))
        if kind == "add_model" and body["name"] in scope:
            out.append({"add_model": {"name": body["name"], "file": files[body["name"]]}})
        elif kind == "add_weld" and all(body[e].split("::")[0] in scope for e in ("parent", "child")):
            out.append(d)
        elif kind == "add_frame" and str(body["X_PF"].get("base_frame", "")).split("::")[0] in scope:
            out.append(d)
    return out
