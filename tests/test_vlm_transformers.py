"""The local transformers backend, run on a tiny random Qwen2.5-VL built offline by the test.

The model (one text layer, one vision block, a 300-token BPE tokenizer trained here on a few
sentences) answers gibberish, but it goes through the same AutoProcessor chat template, image
processor and AutoModelForImageTextToText path as the real 7B model. Nothing is downloaded.
"""

from __future__ import annotations

import builtins
import importlib.util

import numpy as np
import pytest

from effinav.vlm import make_vlm

needs_qwen = pytest.mark.skipif(
    importlib.util.find_spec("torch") is None or importlib.util.find_spec("transformers") is None,
    reason="torch / transformers are not installed (pip install 'effinav[qwen]')",
)

SPECIAL_TOKENS = [
    "<|endoftext|>", "<|im_start|>", "<|im_end|>", "<|vision_start|>", "<|vision_end|>",
    "<|image_pad|>", "<|video_pad|>",
]
CHAT_TEMPLATE = (
    "{% for message in messages %}<|im_start|>{{ message['role'] }}\n"
    "{% if message['content'] is string %}{{ message['content'] }}{% else %}"
    "{% for part in message['content'] %}"
    "{% if part['type'] == 'image' %}<|vision_start|><|image_pad|><|vision_end|>"
    "{% elif part['type'] == 'text' %}{{ part['text'] }}{% endif %}"
    "{% endfor %}{% endif %}<|im_end|>\n{% endfor %}"
    "{% if add_generation_prompt %}<|im_start|>assistant\n{% endif %}"
)


def build_tiny_qwen(folder) -> None:
    """Save a randomly initialised, very small Qwen2.5-VL with its processor to ``folder``."""
    import torch
    from tokenizers import Tokenizer, decoders, models, pre_tokenizers, trainers
    from transformers import (
        PreTrainedTokenizerFast,
        Qwen2_5_VLConfig,
        Qwen2_5_VLForConditionalGeneration,
        Qwen2_5_VLProcessor,
        Qwen2VLImageProcessor,
    )
    from transformers.models.qwen2_vl.video_processing_qwen2_vl import Qwen2VLVideoProcessor

    bpe = Tokenizer(models.BPE())
    bpe.pre_tokenizer = pre_tokenizers.ByteLevel(add_prefix_space=False)
    bpe.decoder = decoders.ByteLevel()
    trainer = trainers.BpeTrainer(
        vocab_size=300, special_tokens=SPECIAL_TOKENS,
        initial_alphabet=pre_tokenizers.ByteLevel.alphabet(),
    )
    bpe.train_from_iterator(
        ["To find the bed, which of the given areas is the best to reach?",
         "Area 2 leads to a bedroom.", "user assistant system yes no"],
        trainer,
    )
    tokenizer = PreTrainedTokenizerFast(
        tokenizer_object=bpe, eos_token="<|im_end|>", pad_token="<|endoftext|>"
    )
    ids = {token: tokenizer.convert_tokens_to_ids(token) for token in SPECIAL_TOKENS}
    processor = Qwen2_5_VLProcessor(
        image_processor=Qwen2VLImageProcessor(min_pixels=28 * 28, max_pixels=56 * 56),
        tokenizer=tokenizer,
        video_processor=Qwen2VLVideoProcessor(),
        chat_template=CHAT_TEMPLATE,
    )
    config = Qwen2_5_VLConfig(
        text_config={
            "vocab_size": len(tokenizer), "hidden_size": 32, "intermediate_size": 64,
            "num_hidden_layers": 1, "num_attention_heads": 2, "num_key_value_heads": 1,
            "max_position_embeddings": 512,
            "rope_parameters": {"rope_type": "default", "rope_theta": 10000.0,
                                "mrope_section": [2, 3, 3]},
            "bos_token_id": ids["<|endoftext|>"], "eos_token_id": ids["<|im_end|>"],
            "pad_token_id": ids["<|endoftext|>"],
        },
        vision_config={
            "depth": 1, "hidden_size": 32, "intermediate_size": 64, "num_heads": 2,
            "out_hidden_size": 32, "fullatt_block_indexes": [0], "window_size": 56,
        },
        image_token_id=ids["<|image_pad|>"], video_token_id=ids["<|video_pad|>"],
        vision_start_token_id=ids["<|vision_start|>"], vision_end_token_id=ids["<|vision_end|>"],
    )
    torch.manual_seed(0)
    Qwen2_5_VLForConditionalGeneration(config).save_pretrained(folder)
    processor.save_pretrained(folder)


@pytest.fixture(scope="module")
def tiny_model_dir(tmp_path_factory):
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("HF_HUB_OFFLINE", "1")
        folder = tmp_path_factory.mktemp("tiny_qwen25_vl")
        build_tiny_qwen(folder)
        yield folder


@pytest.fixture(scope="module")
def tiny_vlm(tiny_model_dir):
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("HF_HUB_OFFLINE", "1")
        yield make_vlm("transformers", model=str(tiny_model_dir), max_new_tokens=6)


@needs_qwen
@pytest.mark.slow
def test_answers_about_images_and_records_latency(tiny_vlm):
    image = np.random.default_rng(0).integers(0, 256, size=(40, 60, 3), dtype=np.uint8)
    answer = tiny_vlm.ask([image], "To find the bed, which of the given areas is the best?")
    assert answer.ok and isinstance(answer.text, str) and answer.latency_s > 0
    assert "To find the bed" not in answer.text  # only the new tokens are decoded
    assert tiny_vlm.device in ("cpu", "cuda")


@needs_qwen
@pytest.mark.slow
def test_text_only_and_several_images(tiny_vlm):
    image = np.zeros((30, 30, 3), dtype=np.uint8)
    assert tiny_vlm.ask([], "Reply yes or no.").ok
    assert tiny_vlm.ask([image, image], "Compare.").ok


@needs_qwen
@pytest.mark.slow
def test_model_arg_after_the_colon(tiny_model_dir):
    vlm = make_vlm(f"transformers:{tiny_model_dir}", max_new_tokens=2, device="cpu")
    assert vlm.device == "cpu" and str(tiny_model_dir) in repr(vlm)


@needs_qwen
def test_a_missing_folder_is_a_clear_error(tmp_path):
    with pytest.raises(FileNotFoundError, match="local model folder"):
        make_vlm("transformers", model=str(tmp_path / "nope"))
    with pytest.raises(ValueError, match="--vlm-model PATH"):
        make_vlm("transformers")


@needs_qwen
@pytest.mark.slow
@pytest.mark.parametrize("keep, words", [
    (lambda name: name == "config.json", "Can't load image processor"),
    (lambda name: name != "model.safetensors", "no file named model.safetensors"),
], ids=["config only", "no weights"])
def test_a_folder_that_is_not_a_whole_model_is_one_clear_error(tiny_model_dir, tmp_path,
                                                                keep, words):
    """Was an OSError traceback from inside transformers: now one line that names the folder,
    what transformers missed, and what save_pretrained should have written."""
    for path in tiny_model_dir.iterdir():
        if keep(path.name):
            (tmp_path / path.name).write_bytes(path.read_bytes())
    with pytest.raises(ValueError, match=r"is not a model folder transformers can load \(.*\); "
                                         r"it needs what save_pretrained writes") as err:
        make_vlm("transformers", model=str(tmp_path))
    assert str(err.value).startswith(f"--vlm-model {tmp_path} ")
    assert words in str(err.value) and ".)" not in str(err.value)


@needs_qwen
@pytest.mark.slow
def test_an_unknown_dtype_is_named(tiny_model_dir):
    with pytest.raises(ValueError, match="dtype 'float33' is not a torch dtype"):
        make_vlm("transformers", model=str(tiny_model_dir), dtype="float33")


def test_missing_extra_is_named(monkeypatch, tmp_path):
    """Runs with or without torch: when it is installed, its import is made to fail."""
    real_import = builtins.__import__

    def no_torch(name, *args, **kwargs):
        if name == "torch":
            raise ModuleNotFoundError("No module named 'torch'", name="torch")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_torch)
    with pytest.raises(ImportError, match=r"'qwen' extra \(\w+ is missing\).*effinav\[qwen\]"):
        make_vlm("transformers", model=str(tmp_path))
