"""The OpenAI-compatible client against a real HTTP server on 127.0.0.1 run by the test."""

from __future__ import annotations

import base64
import json
import socket
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import cv2
import numpy as np
import pytest

from effinav.vlm import ask_choice
from effinav.vlm.base import VLMError
from effinav.vlm.openai_client import OpenAICompatibleVLM, image_data_url

KEY = "sk-test-secret-0123456789"


def completion(text: str) -> bytes:
    return json.dumps({"choices": [{"message": {"role": "assistant", "content": text}}]}).encode()


class FakeServer:
    """Answers each request with the next canned (status, body, delay_s); records requests."""

    def __init__(self):
        self.replies: list[tuple[int, bytes, float]] = []
        self.requests: list[dict] = []
        fake = self

        class Handler(BaseHTTPRequestHandler):
            def _reply(self):
                length = int(self.headers.get("Content-Length", 0))
                body = self.rfile.read(length) if length else b""
                fake.requests.append(
                    {
                        "method": self.command,
                        "path": self.path,
                        "headers": dict(self.headers),
                        "json": json.loads(body) if body else None,
                    }
                )
                status, payload, delay = fake.replies.pop(0)
                time.sleep(delay)
                try:
                    self.send_response(status)
                    self.send_header("Content-Type", "application/json")
                    self.send_header("Content-Length", str(len(payload)))
                    self.end_headers()
                    self.wfile.write(payload)
                except (BrokenPipeError, ConnectionResetError):
                    pass  # the client gave up waiting, as the timeout test wants

            do_GET = do_POST = _reply

            def log_message(self, *args):
                pass

        self.server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.server.daemon_threads = True
        self.server.block_on_close = False
        self.url = f"http://127.0.0.1:{self.server.server_address[1]}/v1"
        self.thread = threading.Thread(
            target=self.server.serve_forever, kwargs={"poll_interval": 0.05}, daemon=True
        )
        self.thread.start()

    def close(self):
        self.server.shutdown()
        self.server.server_close()


@pytest.fixture(scope="module")
def shared_server():
    fake = FakeServer()
    yield fake
    fake.close()


@pytest.fixture
def server(shared_server):
    shared_server.replies.clear()
    shared_server.requests.clear()
    return shared_server


@pytest.fixture(autouse=True)
def api_key(monkeypatch):
    monkeypatch.setenv("EFFINAV_VLM_API_KEY", KEY)
    monkeypatch.setenv("OPENAI_API_KEY", "sk-other")


def rgb_image() -> np.ndarray:
    rng = np.random.default_rng(0)
    return rng.integers(0, 256, size=(12, 16, 3), dtype=np.uint8)


def client(server, **kw) -> OpenAICompatibleVLM:
    kw.setdefault("backoff_s", 0.0)
    return OpenAICompatibleVLM(server.url, model=kw.pop("model", "qwen2.5-vl-7b"), **kw)


def decode_data_url(url: str) -> np.ndarray:
    header, data = url.split(",", 1)
    assert header in ("data:image/png;base64", "data:image/jpeg;base64")
    bgr = cv2.imdecode(np.frombuffer(base64.b64decode(data), np.uint8), cv2.IMREAD_COLOR)
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)


def test_request_carries_model_key_prompt_and_the_exact_image(server):
    server.replies = [(200, completion("Area 2."), 0.0)]
    image = rgb_image()
    answer = client(server, max_tokens=64).ask([image], "Which area?")
    assert answer.ok and answer.text == "Area 2." and answer.retries == 0
    assert answer.latency_s > 0
    (request,) = server.requests
    assert request["method"] == "POST" and request["path"] == "/v1/chat/completions"
    assert request["headers"]["Authorization"] == f"Bearer {KEY}"
    body = request["json"]
    assert body["model"] == "qwen2.5-vl-7b" and body["max_tokens"] == 64
    assert "temperature" not in body
    (message,) = body["messages"]
    image_part, text_part = message["content"]
    assert image_part["type"] == "image_url"
    np.testing.assert_array_equal(decode_data_url(image_part["image_url"]["url"]), image)
    assert text_part == {"type": "text", "text": "Which area?"}


def test_the_key_never_shows_in_repr_or_exchange(server):
    server.replies = [(200, completion("Area 1 looks good."), 0.0), (200, completion("1"), 0.0)]
    vlm = client(server)
    exchange = ask_choice(vlm, [rgb_image()], "bed", 2)
    assert exchange.parsed == 1 and exchange.accepted
    assert KEY not in repr(vlm) and KEY not in str(vlm) and "api_key=set" in repr(vlm)
    assert KEY not in repr(exchange)
    assert all(r["headers"]["Authorization"] == f"Bearer {KEY}" for r in server.requests)
    assert server.requests[1]["json"]["messages"][0]["content"][0]["type"] == "text"


def test_openai_api_key_is_the_fallback(server, monkeypatch):
    monkeypatch.delenv("EFFINAV_VLM_API_KEY")
    server.replies = [(200, completion("ok"), 0.0)]
    client(server).ask([], "q")
    assert server.requests[0]["headers"]["Authorization"] == "Bearer sk-other"


def test_no_key_sends_no_authorization(server, monkeypatch):
    monkeypatch.delenv("EFFINAV_VLM_API_KEY")
    monkeypatch.delenv("OPENAI_API_KEY")
    server.replies = [(200, completion("ok"), 0.0)]
    vlm = client(server)
    assert vlm.ask([], "q").ok and "api_key=unset" in repr(vlm)
    assert "Authorization" not in server.requests[0]["headers"]


def test_server_errors_are_retried_until_success(server):
    server.replies = [(500, b"boom", 0.0), (503, b"busy", 0.0), (200, completion("3"), 0.0)]
    answer = client(server, max_retries=2).ask([rgb_image()], "q")
    assert answer.ok and answer.text == "3" and answer.retries == 2
    assert len(server.requests) == 3


def test_rate_limit_is_retried(server):
    server.replies = [(429, b'{"error": "slow down"}', 0.0), (200, completion("yes"), 0.0)]
    answer = client(server).ask([], "q")
    assert answer.text == "yes" and answer.retries == 1


def test_retries_run_out_with_an_error(server):
    server.replies = [(500, b"boom", 0.0)] * 2
    answer = client(server, max_retries=1).ask([], "q")
    assert not answer.ok and answer.text == "" and answer.retries == 1
    assert "HTTP 500" in answer.error and "boom" in answer.error and "2 attempt" in answer.error


@pytest.mark.parametrize("status", [400, 401, 404])
def test_client_errors_fail_at_once_with_the_server_message(server, status):
    server.replies = [(status, b'{"error": "model qwen-x does not exist"}', 0.0)]
    answer = client(server, max_retries=3).ask([], "q")
    assert not answer.ok and answer.retries == 0 and len(server.requests) == 1
    assert f"HTTP {status}" in answer.error and "qwen-x does not exist" in answer.error
    assert "--vlm-model" in answer.error


def test_an_echoed_key_is_redacted_from_errors(server):
    server.replies = [(401, f'{{"error": "bad key Bearer {KEY}"}}'.encode(), 0.0)]
    answer = client(server).ask([], "q")
    assert KEY not in answer.error and "***" in answer.error


def test_a_reply_slower_than_the_timeout_is_a_timeout_error(server):
    server.replies = [(200, completion("late"), 2.0)]
    answer = client(server, timeout_s=0.2, max_retries=0).ask([], "q")
    assert not answer.ok and "within 0.2 s" in answer.error
    assert answer.latency_s < 1.5


def test_a_timeout_then_a_quick_reply_succeeds(server):
    server.replies = [(200, completion("late"), 2.0), (200, completion("on time"), 0.0)]
    answer = client(server, timeout_s=0.3, max_retries=1).ask([], "q")
    assert answer.text == "on time" and answer.retries == 1


def test_malformed_json_is_a_clear_error(server):
    server.replies = [(200, b"<html>not an API</html>", 0.0)]
    answer = client(server, max_retries=2).ask([], "q")
    assert not answer.ok and "is not JSON" in answer.error and "<html>" in answer.error
    assert len(server.requests) == 1


def test_a_reply_without_choices_is_a_clear_error(server):
    server.replies = [(200, b'{"choices": []}', 0.0)]
    answer = client(server).ask([], "q")
    assert "choices[0].message.content" in answer.error


def test_content_parts_are_joined(server):
    content = [{"type": "text", "text": "Area "}, {"text": "2"}]
    parts = {"choices": [{"message": {"content": content}}]}
    server.replies = [(200, json.dumps(parts).encode(), 0.0)]
    assert client(server).ask([], "q").text == "Area 2"


def _closed_port() -> int:
    """A port nothing listens on (bound, then let go)."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def test_unreachable_server_is_retried_then_reported():
    vlm = OpenAICompatibleVLM(f"http://127.0.0.1:{_closed_port()}/v1", model="m", max_retries=1,
                              backoff_s=0)
    answer = vlm.ask([], "q")
    assert not answer.ok and answer.retries == 1 and "cannot reach" in answer.error


def test_model_is_discovered_from_the_server_when_not_given(server):
    server.replies = [
        (200, json.dumps({"data": [{"id": "Qwen/Qwen2.5-VL-7B-Instruct"}]}).encode(), 0.0),
        (200, completion("ok"), 0.0),
        (200, completion("again"), 0.0),
    ]
    vlm = client(server, model=None)
    assert vlm.ask([], "q").text == "ok" and vlm.ask([], "q").text == "again"
    assert [r["path"] for r in server.requests] == [
        "/v1/models", "/v1/chat/completions", "/v1/chat/completions",
    ]
    assert server.requests[1]["json"]["model"] == "Qwen/Qwen2.5-VL-7B-Instruct"


def test_full_endpoint_url_and_temperature(server):
    server.replies = [(200, completion("ok"), 0.0)]
    vlm = OpenAICompatibleVLM(
        server.url + "/chat/completions", model="m", temperature=0.2, image_format="jpeg"
    )
    vlm.ask([rgb_image()], "q")
    body = server.requests[0]["json"]
    assert server.requests[0]["path"] == "/v1/chat/completions" and body["temperature"] == 0.2
    url = body["messages"][0]["content"][0]["image_url"]["url"]
    assert url.startswith("data:image/jpeg;base64,")
    assert decode_data_url(url).shape == (12, 16, 3)


@pytest.mark.parametrize("url", ["notaurl", "127.0.0.1:8000/v1", "ftp://host/v1", "http://"])
def test_an_address_that_is_not_http_is_refused_at_once(url):
    with pytest.raises(ValueError, match="must be an http:// or https:// address"):
        OpenAICompatibleVLM(url, model="m")


def test_png_data_url_round_trips():
    image = rgb_image()
    np.testing.assert_array_equal(decode_data_url(image_data_url(image)), image)


def test_the_server_check_says_when_nothing_answers():
    vlm = OpenAICompatibleVLM(f"http://127.0.0.1:{_closed_port()}/v1", model="m")
    with pytest.raises(VLMError, match="no OpenAI-compatible VLM server answers at http://"):
        vlm.check_server()


@pytest.mark.parametrize("status", [401, 403])
def test_the_server_check_says_when_the_key_is_refused(server, status):
    server.replies = [(status, b'{"error": "invalid key"}', 0.0)]
    with pytest.raises(VLMError, match="refuses the API key"):
        client(server).check_server()


@pytest.mark.parametrize("status", [404, 503, 429])
def test_a_server_without_a_model_list_or_busy_now_passes_the_check(server, status):
    server.replies = [(status, b'{"error": "x"}', 0.0)]
    vlm = client(server)
    vlm.check_server()
    assert [r["path"] for r in server.requests] == ["/v1/models"] and vlm.model == "qwen2.5-vl-7b"


def test_the_server_check_learns_the_model(server):
    server.replies = [(200, json.dumps({"data": [{"id": "served-model"}]}).encode(), 0.0),
                      (200, completion("ok"), 0.0)]
    vlm = client(server, model=None)
    vlm.check_server()
    assert vlm.model == "served-model" and vlm.ask([], "q").text == "ok"
    assert [r["path"] for r in server.requests] == ["/v1/models", "/v1/chat/completions"]


def test_the_cli_check_records_the_served_model(server):
    import argparse

    from app.agent_setup import check_agent_args

    server.replies = [(200, json.dumps({"data": [{"id": "served-model"}]}).encode(), 0.0)]
    args = argparse.Namespace(agent="effinav", vlm="openai", vlm_url=server.url, vlm_model=None,
                              vlm_timeout=None, detector="auto")
    check_agent_args(args)
    assert args.vlm_model == "served-model"


def test_a_replay_hands_over_to_the_server(server, tmp_path):
    """``--vlm replay:FILE --vlm-then openai --vlm-url URL``: the options are the server's,
    it is checked before the run, and it answers once the file runs out."""
    import argparse

    from app.agent_setup import build_vlm, check_agent_args

    answers = tmp_path / "answers.jsonl"
    answers.write_text('{"answer": "2"}\n')
    server.replies = [(200, json.dumps({"data": [{"id": "served-model"}]}).encode(), 0.0),
                      (200, completion("3"), 0.0)]
    args = argparse.Namespace(agent="effinav", vlm=f"replay:{answers}", vlm_then="openai",
                              vlm_url=server.url, vlm_model=None, vlm_timeout=None,
                              detector="auto")
    check_agent_args(args)
    assert args.vlm_model == "served-model"
    vlm = build_vlm(args)
    assert [vlm.ask([], "q").text, vlm.ask([], "q").text] == ["2", "3"]
    assert [r["path"] for r in server.requests] == ["/v1/models", "/v1/chat/completions"]
    assert server.requests[1]["json"]["model"] == "served-model"
