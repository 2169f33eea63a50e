"""A local Qwen2.5-VL (or any image-text-to-text model) run in-process with transformers.

For machines with a GPU and the weights on disk, no server needed. torch and transformers are
imported only when this backend is built, so the core library installs without them (they are
the ``qwen`` extra). Weights are read from a local folder only: nothing is downloaded.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from effinav.optional import MissingExtraError
from effinav.vlm.base import VLM, VLMError


def _import_qwen_deps():
    """torch, transformers and PIL, or an ImportError that says how to install them."""
    try:
        import PIL.Image
        import torch
        import transformers
    except ImportError as exc:
        raise MissingExtraError(
            f"the transformers VLM backend needs the 'qwen' extra ({exc.name} is missing): "
            "pip install 'effinav[qwen]'"
        ) from exc
    return torch, transformers, PIL.Image


def _load(transformers, path: Path, torch_dtype):
    """The processor and the model saved in ``path``. A folder that lacks a part of them (no
    preprocessor config, no weights, an unknown model type) raises transformers' own OSError or
    ValueError from deep inside; it becomes one ValueError that names the folder, since the
    user fixes it by pointing ``--vlm-model`` elsewhere."""
    try:
        processor = transformers.AutoProcessor.from_pretrained(path, local_files_only=True)
        model = transformers.AutoModelForImageTextToText.from_pretrained(
            path, dtype=torch_dtype, local_files_only=True
        )
    except (OSError, ValueError, KeyError) as exc:
        reason = str(exc).split(". ")[0].strip().rstrip(".") or type(exc).__name__
        raise ValueError(
            f"--vlm-model {path} is not a model folder transformers can load ({reason}); "
            "it needs what save_pretrained writes: config, weights and processor files"
        ) from None
    return processor, model


class TransformersVLM(VLM):
    """Qwen2.5-VL through ``AutoModelForImageTextToText`` and ``AutoProcessor``.

    The timeout becomes generate's ``max_time``: a slow answer is cut short rather than lost.
    """

    name = "transformers"

    def __init__(
        self,
        model_path: str | Path,
        device: str | None = None,
        dtype: str = "auto",
        max_new_tokens: int = 512,
        timeout_s: float | None = None,
    ) -> None:
        """``model_path`` is a local folder saved with ``save_pretrained`` (config, weights,
        processor). ``device`` None picks ``cuda`` when available, else ``cpu``; ``dtype``
        ``auto`` is bfloat16 on GPU and float32 on CPU, or name one (``float16`` ...)."""
        super().__init__(timeout_s, max_retries=0)
        torch, transformers, self._pil_image = _import_qwen_deps()
        path = Path(model_path)
        if not path.is_dir():
            raise FileNotFoundError(
                f"--vlm-model must be a local model folder for the transformers backend, "
                f"{path} is not one (nothing is downloaded)"
            )
        self._torch = torch
        self.device = device or ("cuda" if torch.cuda.is_available() else "cpu")
        if dtype == "auto":
            torch_dtype = torch.bfloat16 if self.device.startswith("cuda") else torch.float32
        elif isinstance(getattr(torch, dtype, None), torch.dtype):
            torch_dtype = getattr(torch, dtype)
        else:
            raise ValueError(f"dtype {dtype!r} is not a torch dtype (float32, bfloat16, ...)")
        self.model_path = path
        self.max_new_tokens = max_new_tokens
        self.processor, self.model = _load(transformers, path, torch_dtype)
        self.model.to(self.device).eval()

    def __repr__(self) -> str:
        return f"{type(self).__name__}(model_path={str(self.model_path)!r}, device={self.device!r})"

    def _answer(self, images: list[np.ndarray], prompt: str) -> str:
        content: list[dict] = [
            {"type": "image", "image": self._pil_image.fromarray(image)} for image in images
        ]
        content.append({"type": "text", "text": prompt})
        try:
            inputs = self.processor.apply_chat_template(
                [{"role": "user", "content": content}],
                add_generation_prompt=True,
                tokenize=True,
                return_dict=True,
                return_tensors="pt",
            ).to(self.device)
            with self._torch.inference_mode():
                output = self.model.generate(
                    **inputs, max_new_tokens=self.max_new_tokens, max_time=self.timeout_s
                )
        except RuntimeError as exc:  # CUDA out of memory and other torch failures
            raise VLMError(f"local generation with {self.model_path} failed: {exc}") from exc
        new_tokens = output[:, inputs["input_ids"].shape[1] :]
        return self.processor.batch_decode(new_tokens, skip_special_tokens=True)[0].strip()
