"""A VLM behind any OpenAI-compatible chat-completions endpoint, with the standard library only.

vLLM, SGLang, Ollama, LM Studio and DashScope all speak this protocol, so one small client
covers a local Qwen2.5-VL server as well as a hosted one; no ``openai`` package is needed.
Images travel inline as base64 data URLs, so the server needs no access to our files.

The API key comes from ``EFFINAV_VLM_API_KEY`` (else ``OPENAI_API_KEY``) and is only ever put in
the ``Authorization`` header: it is not stored in answers, errors or ``repr``.
"""

from __future__ import annotations

import base64
import http.client
import json
import os
import urllib.error
import urllib.request
from urllib.parse import urlsplit

import cv2
import numpy as np

from effinav.vlm.base import VLM, RetryableVLMError, VLMError

API_KEY_ENVS = ("EFFINAV_VLM_API_KEY", "OPENAI_API_KEY")
"""Where the API key is read from, first match wins."""

DEFAULT_URL = "http://127.0.0.1:8000/v1"
"""vLLM's default address; ``--vlm-url`` overrides it."""


class OpenAICompatibleVLM(VLM):
    """Ask a chat-completions server; transient failures are retried with exponential back-off.

    Connection errors, timeouts, HTTP 429 and 5xx are retried; any other HTTP error (wrong model
    name, bad key, bad URL) fails at once with the server's message, since asking again would
    only repeat it.
    """

    name = "openai"

    def __init__(
        self,
        url: str = DEFAULT_URL,
        model: str | None = None,
        timeout_s: float = 60.0,
        max_retries: int = 2,
        backoff_s: float = 0.5,
        max_tokens: int = 512,
        temperature: float | None = None,
        image_format: str = "png",
    ) -> None:
        """``url`` is the API base (``.../v1``) or the full ``.../chat/completions`` address.
        Without ``model`` the first model the server lists under ``/models`` is used (vLLM
        serves one). ``temperature`` None leaves the server's default. ``image_format`` is
        ``png`` (lossless, what the agent drew) or ``jpeg`` (smaller)."""
        super().__init__(timeout_s, max_retries, backoff_s)
        if image_format not in ("png", "jpeg"):
            raise ValueError(f"image_format must be 'png' or 'jpeg', got {image_format!r}")
        try:
            parts = urlsplit(url)
        except ValueError as exc:  # "Invalid IPv6 URL", which names no flag
            raise ValueError(f"--vlm-url {url!r} is not an address ({exc})") from None
        if parts.scheme not in ("http", "https") or not parts.netloc:
            raise ValueError(f"--vlm-url must be an http:// or https:// address such as "
                             f"{DEFAULT_URL}, got {url!r}")
        url = url.rstrip("/")
        self.base_url = url.removesuffix("/chat/completions")
        self.model = model
        self.max_tokens = max_tokens
        self.temperature = temperature
        self.image_format = image_format
        self._api_key = next((os.environ[k] for k in API_KEY_ENVS if os.environ.get(k)), None)

    def __repr__(self) -> str:
        key = "set" if self._api_key else "unset"
        return (
            f"{type(self).__name__}(url={self.base_url!r}, model={self.model!r}, "
            f"timeout_s={self.timeout_s}, api_key={key})"
        )

    def _answer(self, images: list[np.ndarray], prompt: str) -> str:
        content: list[dict] = [
            {"type": "image_url", "image_url": {"url": image_data_url(image, self.image_format)}}
            for image in images
        ]
        content.append({"type": "text", "text": prompt})
        body: dict = {
            "model": self._model_name(),
            "messages": [{"role": "user", "content": content}],
            "max_tokens": self.max_tokens,
        }
        if self.temperature is not None:
            body["temperature"] = self.temperature
        reply = self._request(f"{self.base_url}/chat/completions", body)
        try:
            message = reply["choices"][0]["message"]["content"]
        except (KeyError, IndexError, TypeError):
            raise VLMError(
                f"unexpected reply from {self.base_url}/chat/completions, no "
                f"choices[0].message.content: {self._redact(json.dumps(reply)[:300])}"
            ) from None
        if isinstance(message, list):  # some servers return content parts
            message = "".join(part.get("text", "") for part in message if isinstance(part, dict))
        if not isinstance(message, str):
            raise VLMError(f"reply from {self.base_url} has no text content: {message!r}")
        return message

    def _model_name(self) -> str:
        """The configured model, else the first one the server lists (asked once)."""
        if self.model is None:
            self.model = self._first_model(self._request(f"{self.base_url}/models", None))
        return self.model

    def _first_model(self, listing) -> str:
        try:
            return str(listing["data"][0]["id"])
        except (KeyError, IndexError, TypeError):
            raise VLMError(
                f"no --vlm-model given and {self.base_url}/models lists no model"
            ) from None

    def check_server(self) -> None:
        """Raise VLMError when nothing answers at the URL or the server refuses the key; and
        learn the model name if none was given. One GET of ``/models``, before a run starts:
        otherwise every decision of every episode waits out its retries and falls back, and a
        whole evaluation quietly measures the nearest-frontier agent. A server without that
        endpoint (HTTP 404), or busy now (5xx, 429), is there and passes."""
        try:
            listing = self._request(f"{self.base_url}/models", None)
        except VLMError as exc:
            if exc.status is None:
                raise VLMError(f"no OpenAI-compatible VLM server answers at {self.base_url}: {exc} "
                               "(start the server, or check --vlm-url)") from None
            if exc.status in (401, 403):
                raise VLMError(f"the VLM server at {self.base_url} refuses the API key "
                               f"(EFFINAV_VLM_API_KEY / OPENAI_API_KEY): {exc}") from None
            return
        if self.model is None:
            self.model = self._first_model(listing)

    def _request(self, url: str, body: dict | None) -> dict:
        """POST ``body`` (or GET when None) and return the decoded JSON reply."""
        headers = {"Content-Type": "application/json", "Accept": "application/json"}
        if self._api_key:
            headers["Authorization"] = f"Bearer {self._api_key}"
        data = None if body is None else json.dumps(body).encode("utf-8")
        request = urllib.request.Request(url, data=data, headers=headers)
        try:
            with urllib.request.urlopen(request, timeout=self.timeout_s) as response:
                raw = response.read()
        except urllib.error.HTTPError as exc:
            detail = self._redact(exc.read().decode("utf-8", "replace").strip()[:500])
            message = f"HTTP {exc.code} {exc.reason} from {url}: {detail}"
            error = (RetryableVLMError(message) if exc.code == 429 or exc.code >= 500 else
                     VLMError(f"{message} (check --vlm-url, --vlm-model and the API key)"))
            error.status = exc.code
            raise error from None
        except TimeoutError:
            raise RetryableVLMError(f"no reply from {url} within {self.timeout_s} s") from None
        except urllib.error.URLError as exc:
            if isinstance(exc.reason, TimeoutError):
                raise RetryableVLMError(f"no reply from {url} within {self.timeout_s} s") from None
            raise RetryableVLMError(f"cannot reach {url}: {exc.reason}") from None
        except (http.client.HTTPException, ConnectionError) as exc:
            raise RetryableVLMError(f"connection to {url} failed: {exc!r}") from None
        try:
            return json.loads(raw)
        except (json.JSONDecodeError, UnicodeDecodeError):
            snippet = self._redact(raw[:200].decode("utf-8", "replace"))
            raise VLMError(f"reply from {url} is not JSON: {snippet!r}") from None

    def _redact(self, text: str) -> str:
        """``text`` with the API key blanked out, in case a server echoes our headers."""
        return text.replace(self._api_key, "***") if self._api_key else text


def image_data_url(image: np.ndarray, image_format: str = "png") -> str:
    """An RGB uint8 image as a ``data:image/...;base64,...`` URL (PNG lossless, JPEG q=90)."""
    bgr = cv2.cvtColor(np.ascontiguousarray(image), cv2.COLOR_RGB2BGR)
    params = [cv2.IMWRITE_JPEG_QUALITY, 90] if image_format == "jpeg" else []
    ok, encoded = cv2.imencode(f".{image_format}", bgr, params)
    if not ok:
        raise ValueError(f"could not encode a {image.shape} image as {image_format}")
    return f"data:image/{image_format};base64,{base64.b64encode(encoded.tobytes()).decode('ascii')}"
