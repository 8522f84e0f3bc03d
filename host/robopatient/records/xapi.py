"""An exam as xAPI 1.0.3 statements, and the HTTP client that posts them to a learning record store.

Two statements per exam, built only from the exam folder's `exam.json` and `debrief.json`:

- **attempted** (`http://adlnet.gov/expapi/verbs/attempted`), timestamp = when the exam began
  (exam.json `created`, the kiosk's local time with its UTC offset); sent for every exam that
  ended, finished or interrupted.
- **completed** (`http://adlnet.gov/expapi/verbs/completed`), timestamp = when the debrief was
  written (`finished`); only for an exam with a debrief. `result`:
  - `score.scaled` = score / 100 (0..1), with `raw`, `min` 0 and `max` 100;
  - `success` = verdict == "pass"; left out when the debrief has no verdict (an older debrief);
  - `completion` = true; `duration` = the exam's duration as ISO 8601 (`PT41.5S`);
  - `extensions[<base>extension/checklist]` = the checklist, one object per item: `id`, `passed`,
    `critical`, `detail` (items of older debriefs: `id` = their text);
  - `extensions[<base>extension/answer]` = the region named and whether it was right.

Both: `actor` = an Agent with `account {homePage: account_home_page, name: trainee id}`; `object`
= the Activity `<activity_base>case/<case name>` (type `http://adlnet.gov/expapi/activities/simulation`,
its name the case title); `context.registration` = one UUID per exam (so an LRS groups the two);
`context.platform` = "Robopatient <version>"; `context.extensions[<base>extension/mode]` = practice
or assessment, `[<base>extension/kiosk]` = the kiosk's host name.

Statement ids are UUID 5 of (the kiosk's host name, the exam folder's name, the verb): the same exam
always gives the same ids, so a resend is idempotent at any conformant LRS (an equal statement with
a known id is accepted and not stored twice). Exams without a trainee id have no actor and are not
sent.
"""

from __future__ import annotations

import base64
import json
import math
import os
import urllib.error
import urllib.request
import uuid
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import Any, TypeGuard

from robopatient import __version__, files
from robopatient.config import ConfigError, XapiConfig
from robopatient.errors import InputError

VERSION = "1.0.3"
PASSWORD_ENV = "ROBOPATIENT_XAPI_PASSWORD"
NAMESPACE = uuid.UUID("6f1d3a52-9c1e-5b7a-8d61-6a3c2f0e4b19")  # robopatient statement ids
VERBS = {"attempted": "http://adlnet.gov/expapi/verbs/attempted",
         "completed": "http://adlnet.gov/expapi/verbs/completed"}
ACTIVITY_TYPE = "http://adlnet.gov/expapi/activities/simulation"


class XapiError(Exception):
    """A request the LRS refused or could not be sent; `retry` says whether it may succeed later."""

    def __init__(self, message: str, retry: bool, status: int | None = None):
        super().__init__(message)
        self.retry = retry
        self.status = status


def _timestamp(local_iso: str, path: Path) -> str:
    """exam.json's naive local time as ISO 8601 with the kiosk's UTC offset."""
    try:
        return datetime.fromisoformat(local_iso).astimezone().isoformat(timespec="milliseconds")
    except ValueError:  # the one parse of one value: the file's, not a bug
        raise InputError(path, f"{local_iso!r} is not a date and time (ISO 8601)") from None


def _read(path: Path) -> dict[str, Any]:
    """An exam folder's JSON file, through the input gate (regular, no link, size and nesting bounded)."""
    data = files.read_json(path, "debrief", no_follow=True)
    if not isinstance(data, dict):
        raise InputError(path, "not a JSON object")
    return data


def _finite(value: Any) -> TypeGuard[float]:
    """A number a statement can carry (a NaN or infinite score or duration is left out)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _checklist(items: Any) -> list[dict[str, Any]]:
    out = []
    for item in items if isinstance(items, list) else []:
        if isinstance(item, dict):
            key = item.get("id") or item.get("item") or ""
            out.append({"id": str(key), "passed": bool(item.get("passed")), "critical": bool(item.get("critical")),
                        "detail": str(item.get("detail") or item.get("item") or "")})
    return out


def exam_statements(folder: str | Path, config: XapiConfig) -> list[dict[str, Any]]:
    """The statements of one ended exam (finished or interrupted); [] for an exam still running,
    or one without a trainee id. Raises ValueError for a folder that is not a readable exam."""
    folder = Path(folder)
    meta = _read(folder / "exam.json")
    trainee = str(meta.get("trainee") or "")
    has_debrief = (folder / "debrief.json").exists()
    if not trainee or not (has_debrief or (folder / "interrupted.json").exists()):
        return []
    node = str((meta.get("host") or {}).get("node") or "")
    case: dict[str, Any] = meta["case"] if isinstance(meta.get("case"), dict) else {}
    case_name = str(case.get("name") or "unknown")
    base = config.activity_base if config.activity_base.endswith("/") else config.activity_base + "/"
    ext = base + "extension/"

    def sid(verb: str) -> str:
        return str(uuid.uuid5(NAMESPACE, f"{node}/{folder.name}/{verb}"))

    common: dict[str, Any] = {
        "actor": {"objectType": "Agent", "account": {"homePage": config.account_home_page, "name": trainee}},
        "object": {"objectType": "Activity", "id": base + "case/" + case_name,
                   "definition": {"type": ACTIVITY_TYPE,
                                  "name": {"en-US": str(case.get("title") or case_name)}}},
        "context": {"registration": sid("registration"), "platform": f"Robopatient {__version__}",
                    "language": "en-US",
                    "extensions": {ext + "mode": str(meta.get("mode") or ""), ext + "kiosk": node}},
    }
    created = str(meta.get("created") or "")
    out = [{"id": sid("attempted"), "verb": {"id": VERBS["attempted"], "display": {"en-US": "attempted"}},
            **common, "timestamp": _timestamp(created, folder / "exam.json")}]
    if not has_debrief:
        return out
    d = _read(folder / "debrief.json")
    score = d.get("score")
    result: dict[str, Any] = {"completion": True}
    if _finite(score):
        s = min(max(float(score), 0.0), 100.0)
        result["score"] = {"scaled": round(s / 100.0, 4), "raw": round(s, 2), "min": 0, "max": 100}
    if d.get("verdict") in ("pass", "fail"):
        result["success"] = d["verdict"] == "pass"
    duration = d.get("duration_s")
    if _finite(duration):
        result["duration"] = f"PT{max(float(duration), 0.0):.2f}S"
    answer: dict[str, Any] = d["answer"] if isinstance(d.get("answer"), dict) else {}
    result["extensions"] = {ext + "checklist": _checklist(d.get("checklist")),
                            ext + "answer": {"named": answer.get("named"), "correct": answer.get("correct")}}
    finished = str(d.get("finished") or created)
    out.append({"id": sid("completed"), "verb": {"id": VERBS["completed"], "display": {"en-US": "completed"}},
                **common, "result": result, "timestamp": _timestamp(finished, folder / "debrief.json")})
    return out


def password(config: XapiConfig) -> str:
    """The LRS password: the first line of `password_file`, else the environment variable."""
    if config.password_file:
        try:
            return files.read_text(config.password_file, "owner").splitlines()[0].strip()
        except (InputError, IndexError) as exc:  # the gate's message names no secret, only the file
            why = exc.detail() if isinstance(exc, InputError) else "empty"
            raise ConfigError(f"records.xapi.password_file: cannot read {config.password_file}: {why}") from None
    value = os.environ.get(PASSWORD_ENV)
    if value is None:
        raise ConfigError(f"records.xapi: no password: set password_file or the environment variable {PASSWORD_ENV}")
    return value


@dataclass
class LrsClient:
    """POSTs statements to `<endpoint>statements` with HTTP basic auth (urllib: one request at a
    time is all a kiosk sends, so no HTTP library is needed). Errors never contain the password."""

    endpoint: str
    username: str
    secret: str
    timeout_s: float = 10.0

    @classmethod
    def from_config(cls, config: XapiConfig) -> "LrsClient":
        if not config.endpoint.startswith(("http://", "https://")):
            raise ConfigError(f"records.xapi.endpoint: {config.endpoint!r} is not an http(s) URL")
        return cls(config.endpoint, config.username, password(config), config.timeout_s)

    def _request(self, method: str, path: str, body: bytes | None = None) -> tuple[int, bytes]:
        url = self.endpoint + ("" if self.endpoint.endswith("/") else "/") + path
        auth = base64.b64encode(f"{self.username}:{self.secret}".encode()).decode("ascii")
        req = urllib.request.Request(url, data=body, method=method, headers={
            "Authorization": f"Basic {auth}", "X-Experience-API-Version": VERSION,
            "Content-Type": "application/json"})
        try:
            with urllib.request.urlopen(req, timeout=self.timeout_s) as resp:
                return resp.status, resp.read()
        except urllib.error.HTTPError as exc:
            detail = exc.read()[:300].decode("utf-8", "replace")
            # 4xx but 408/429: the LRS refuses these statements or this login; retrying the same
            # request will not help (auth is the exception: a fixed password makes it pass).
            retry = exc.code in (401, 403, 408, 429) or exc.code >= 500
            raise XapiError(f"{method} {url}: HTTP {exc.code} {detail}", retry=retry, status=exc.code) from None
        except (urllib.error.URLError, OSError) as exc:
            reason = getattr(exc, "reason", exc)
            raise XapiError(f"{method} {url}: {reason}", retry=True) from None

    def post(self, statements: list[dict[str, Any]]) -> None:
        """Store the statements (200: stored; 204: all were there already)."""
        self._request("POST", "statements", files.to_json(statements).encode("utf-8"))  # strict JSON

    def get(self, query: str = "") -> dict[str, Any]:
        _, body = self._request("GET", "statements" + (f"?{query}" if query else ""))
        return json.loads(body)
