"""``POST /train`` (train a reasoner on the KB) and ``POST /reload`` (load a stored model)."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated, Any

from fastapi import APIRouter, Depends
from fastapi.responses import JSONResponse

from linkkb.models.cache import TRAIN_DEFAULT
from linkkb.ontology import LinkKBError

from linkkb.app.service.schemas import ReloadRequest, ReloadResponse, TrainRequest, TrainResponse
from linkkb.app.service.core import Service, ServiceError, errors, get_service, refused

router = APIRouter(tags=["models"])
ServiceDep = Annotated[Service, Depends(get_service)]


def model_dir(kb: Any, name: str) -> Path:
    """Where the KB folder keeps the current model of reasoner ``name``."""
    return Path(kb.path) / "models" / name


@router.post("/train", response_model=TrainResponse, responses=errors(400, 401, 413, 422, 503))
def train(body: TrainRequest, service: ServiceDep) -> JSONResponse:
    """Train a reasoner on the KB's observations; the model is stored in the KB folder when there is one."""
    kb = service.kb
    name = body.reasoner or service.reasoner or TRAIN_DEFAULT      # what a plain linkkb train trains
    t0 = time.perf_counter()
    try:
        with refused(422, "config"):
            model = kb.train(name, seed=body.seed, **body.config)      # trains on a snapshot; swaps at the end
    except TypeError as e:
        raise ServiceError(422, f"bad reasoner config: {e}", "config") from None
    seconds = time.perf_counter() - t0
    saved = None
    if kb.path is not None:
        target = model_dir(kb, name)
        if not (target / "config.json").exists():       # the KB saves its own models where it can
            with service.write_lock:
                model.save(target)
        saved = str(target)
    n = int(model.fit_info.get("train_rows", 0)) if hasattr(model, "fit_info") else 0
    return JSONResponse({"reasoner": name, "observations": n or len(kb), "seconds": round(seconds, 3),
                         "saved": saved})


def _inside_models(kb: Any, given: str) -> Path:
    """``given`` (relative to the KB's models/ folder, or absolute) if it lies inside that folder, links
    resolved; 403 otherwise, so a request cannot make the service load files from elsewhere."""
    root = (Path(kb.path) / "models").resolve()
    try:
        folder = (root / given).resolve()
    except (OSError, ValueError):                   # a NUL byte, a loop of links
        folder = root
    if folder != root and root in folder.parents:
        return folder
    raise ServiceError(403, f"model_dir {given[:200]!r} is outside the KB's models folder {root}; give a "
                            "reasoner's folder there, e.g. 'cooccur'", "model_dir")


@router.post("/reload", response_model=ReloadResponse, responses=errors(400, 401, 403, 404, 413, 422))
def reload(body: ReloadRequest, service: ServiceDep) -> JSONResponse:
    """Load a reasoner's model from a model folder / the KB folder."""
    kb = service.kb
    name = body.reasoner or service.default_reasoner()
    if kb.path is None:
        raise ServiceError(404, "this KB has no folder, so it stores no models to reload; start the server "
                                "with --kb DIR", "model_dir")
    folder = _inside_models(kb, body.model_dir) if body.model_dir else model_dir(kb, name)
    if not (folder / "config.json").exists():
        raise ServiceError(404, f"no stored model of {name!r} at {folder}; train one with POST /train", "model_dir")
    try:
        with service.write_lock:
            model = kb.use(folder, reasoner=body.reasoner)
    except (LinkKBError, OSError, ValueError) as e:
        raise ServiceError(422, f"the model at {folder} cannot be loaded: {e}", "model_dir") from None
    return JSONResponse({"reasoner": model.name, "model_dir": str(folder)})
