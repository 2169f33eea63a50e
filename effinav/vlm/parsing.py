"""Read a decision out of a VLM's free-text answer: an area number 1..K, or yes / no.

The agent asks its questions in free text and then asks the VLM to summarise its own answer
("reply with the number only"); these functions read both kinds of text. They are deliberately
conservative: an answer that names two different options, or says "yes and no", gives ``None``
(no decision) rather than a guess, because a wrong decision costs a trip across the house while
``None`` only costs a retry.

Both parsers first normalise the text: Unicode NFKC (full-width digits become ASCII), lower
case, markdown emphasis and code marks (``*``, ``_``, backticks) removed (an underscore inside
a word, as in a JSON key, stays). Any Unicode decimal digit counts as a digit, so ``"٣"``
(Arabic-Indic three) reads as 3. English wording only, which is what the prompts ask for.

**parse_choice(text, num_options)**, in order:

1. A JSON object anywhere in the text with a key such as ``answer``, ``choice``, ``area``,
   ``option`` or ``number`` decides: ``{"answer": 3}``, ``{"choice": "area 2"}``.
2. Otherwise the text is scanned for *mentions* of an option: digits (``3``, ``#3``, ``3rd``;
   not parts of decimals like ``2.5`` and not quantities like ``3 m``), ordinal words after
   "the" or before "one/area/option" (``the third one``), number words after "area/option/#"
   or after a choosing verb (``area two``, ``I pick two``) or alone (``two``), and refusals
   (``none``, ``neither``, ``no area``, ``0``), which count as option 0.
3. A *concluding* mention is the first mention after a cue word (answer, choose, pick,
   select, go with, best, recommend, therefore, so, ...) in the same clause, or a mention
   followed by "is the best" / "is my choice". When concluding mentions exist, the last one
   in the text is the answer (so a long explanation ending "therefore area 3" gives 3); if it
   is followed by "or / and / , / -" and another mention ("3 or 4") there is no decision.
4. Without a conclusion, the text must mention exactly one distinct option.
5. The answer must lie in 1..num_options; 0 (a refusal), negative and out-of-range numbers
   give None.

**parse_yes_no(text)**, in order:

1. A JSON object with a key such as ``answer`` or ``decision`` holding true/false or a
   yes/no string decides.
2. The opening words decide: yes, yeah, sure, definitely, of course, I think so ... give
   True; no, nope, not (really), definitely not, I don't think so ... give False; maybe,
   not sure, it depends ... give None. 👍 ✅ ✔ read as yes, 👎 ❌ ✖ 🚫 as no.
3. Otherwise the last verdict in the text decides: "answer: no", "so, yes", "therefore no",
   or a sentence that is just "Yes." / "No.".
4. A verdict followed by "and/or" the opposite ("yes and no", "yes/no") gives None, as does
   text with no verdict at all.
"""

from __future__ import annotations

import json
import re
import unicodedata

_NUMBER_WORDS = {
    word: value
    for value, word in enumerate(
        "one two three four five six seven eight nine ten".split(), start=1
    )
}
_ORDINAL_WORDS = {
    word: value
    for value, word in enumerate(
        "first second third fourth fifth sixth seventh eighth ninth tenth".split(), start=1
    )
}
_CHOICE_KEYS = ("answer", "choice", "area", "option", "selection", "selected", "number", "region")
_YES_NO_KEYS = ("answer", "decision", "verdict", "result", "response", "good_option", "choice")

_YES_EMOJI = "👍✅✔☑🆗"
_NO_EMOJI = "👎❌✖🚫⛔❎"

_OPTION_NOUN = r"(?:area|option|region|choice|candidate|number|no\.|#)"
_CHOOSING_VERB = r"(?:choose|chose|pick|select|go with|go for|opt for|answer is|answer:)"
_DIGITS = re.compile(
    r"(?<!\d)(?<!\d[.,])(\d+)(?:st|nd|rd|th)?(?![.,]?\d)(?![^\W\d_])"
    r"(?!\s*(?:m|cm|mm|meters?|metres?|ft|feet|%|°|degrees?)\b)"
)
_WORD = re.compile(r"\b[a-z]+\b")
_REFUSAL = re.compile(r"\b(?:none|neither|nothing|no\s+(?:area|option|region|choice|one))\b")
_CUE = re.compile(
    r"\b(?:final answer|answer|choose|chose|choosing|choice|pick|picked|select|selected|"
    r"go with|go for|opt for|recommend|recommended|prefer|best|therefore|thus|hence|so|overall|"
    r"conclusion)\b"
)
_CLAUSE_END = re.compile(
    r"[.!?;](?:\s|$)|\n|\b(?:but|because|since|while|whereas|however|although|though|than)\b"
)
_PRAISE_AFTER = re.compile(
    r"\s*\)?\s*,?\s*(?:is|seems|looks|would be|appears)?\s*(?:to be\s*)?(?:the\s+|my\s+)?"
    r"(?:best|most promising|right choice|my choice|answer)\b"
)
_JOINED_MENTION = re.compile(r"\s*(?:or|and|/|,|&|-|to)\s*" + _OPTION_NOUN + r"?\s*$")


def _normalise(text: str) -> str:
    """NFKC, lower case, markdown emphasis removed, yes/no emoji spelled out."""
    text = unicodedata.normalize("NFKC", text).lower()
    text = re.sub(r"[*`]|(?<!\w)_+|_+(?!\w)", "", text)
    for emoji in _YES_EMOJI:
        text = text.replace(emoji, " yes ")
    for emoji in _NO_EMOJI:
        text = text.replace(emoji, " no ")
    return text.strip()


def _json_value(text: str, keys: tuple[str, ...]) -> object | None:
    """The value under the first known key of any flat JSON object in ``text``."""
    for candidate in re.findall(r"\{[^{}]*\}", text):
        try:
            obj = json.loads(candidate)
        except json.JSONDecodeError:
            continue
        if not isinstance(obj, dict):
            continue
        lowered = {str(key).lower(): value for key, value in obj.items()}
        for key in keys:
            if key in lowered:
                return lowered[key]
    return None


def _mentions(text: str) -> list[tuple[int, int, int]]:
    """Every option mention as (start, end, value), in text order; refusals have value 0."""
    found = []
    for match in _DIGITS.finditer(text):
        start, value = match.start(), int(match.group(1))
        minus = text[start - 1 : start] == "-" and not text[start - 2 : start - 1].isdigit()
        found.append((start, match.end(), -value if minus else value))
    for match in _WORD.finditer(text):
        word, start, end = match.group(), match.start(), match.end()
        before, after = text[:start], text[end:]
        if word in _ORDINAL_WORDS:
            after_the = re.search(r"\bthe\s+$", before) and re.match(r"\s*(?:[^\w\s]|$)", after)
            before_noun = re.match(r"\s+(?:one|area|option|region|choice|candidate)\b", after)
            if after_the or before_noun:
                found.append((start, end, _ORDINAL_WORDS[word]))
        elif word in _NUMBER_WORDS:
            after_noun = re.search(_OPTION_NOUN + r"\s*$", before)
            after_verb = re.search(r"\b" + _CHOOSING_VERB + r"\s+$", before) and not re.match(
                r"\s+of\b", after
            )
            alone = re.fullmatch(r"\W*", before) and re.fullmatch(r"\W*", after)
            if after_noun or after_verb or alone:
                found.append((start, end, _NUMBER_WORDS[word]))
    found += [(m.start(), m.end(), 0) for m in _REFUSAL.finditer(text)]
    return sorted(found)


def _concluding(text: str, mentions: list[tuple[int, int, int]]) -> list[tuple[int, int, int]]:
    """The mentions that state a conclusion: first one after a cue in its clause, or praised."""
    chosen = set()
    for cue in _CUE.finditer(text):
        clause_end = _CLAUSE_END.search(text, cue.end())
        limit = clause_end.start() if clause_end else len(text)
        following = [m for m in mentions if cue.end() <= m[0] < limit]
        if following:
            chosen.add(following[0])
    chosen.update(m for m in mentions if _PRAISE_AFTER.match(text, m[1]))
    return sorted(chosen)


def _is_joined(text: str, mention: tuple[int, int, int], mentions: list) -> bool:
    """True when another, different mention follows ``mention`` after "or", "and", "," ..."""
    for other in mentions:
        if other[0] >= mention[1] and other[2] != mention[2]:
            return bool(_JOINED_MENTION.fullmatch(text[mention[1] : other[0]]))
    return False


def parse_choice(text: str | None, num_options: int) -> int | None:
    """The option number 1..num_options that ``text`` picks, or None (see the module rules)."""
    if not text or num_options < 1:
        return None
    clean = _normalise(text)
    value = _json_value(clean, _CHOICE_KEYS)
    if isinstance(value, int) and not isinstance(value, bool):
        choice = value
    elif isinstance(value, str):
        return parse_choice(value, num_options)
    else:
        mentions = _mentions(clean)
        concluding = _concluding(clean, mentions)
        if concluding:
            final = concluding[-1]
            if _is_joined(clean, final, mentions):
                return None
            choice = final[2]
        else:
            values = {m[2] for m in mentions}
            if len(values) != 1:
                return None
            choice = values.pop()
    return choice if 1 <= choice <= num_options else None


_UNSURE = (
    r"(?:i'?m\s+)?not\s+(?:sure|certain)|unsure|unclear|uncertain|maybe|perhaps|possibly|"
    r"it\s+depends|hard\s+to\s+say|difficult\s+to\s+say|i\s+don'?t\s+know|can'?t\s+tell|"
    r"cannot\s+tell"
)
_NO = (
    r"(?:definitely|absolutely|certainly|probably|likely|surely)\s+not|i\s+don'?t\s+think\s+so|"
    r"not|no|nope|nah|never|negative|false|incorrect"
)
_YES = (
    r"yes|yeah|yep|yup|sure|definitely|absolutely|certainly|of\s+course|correct|true|"
    r"affirmative|indeed|i\s+think\s+so|probably|likely"
)
_LEAD_IN = r"(?:(?:i\s+(?:think|believe|would\s+say)|(?:my\s+)?answer\s*(?:is)?)\W*)?"
_OPENING = [
    (re.compile(rf"{_LEAD_IN}(?:{_UNSURE})\b"), None),
    (re.compile(rf"{_LEAD_IN}(?:{_NO})\b"), False),
    (re.compile(rf"{_LEAD_IN}(?:{_YES})\b"), True),
]
_VERDICT = re.compile(
    r"(?:\b(?:answer|so|therefore|thus|hence|overall|conclusion|verdict|summary)\b\W{0,5}"
    r"(?:(?:is|would be)\W{0,3})?|(?:^|[.!?\n])\s*)(yes|no)\b(?=\s*(?:[.!,;:)]|$|\s+(?:and|or)\b))"
)
_BOTH_WAYS = re.compile(r"\W*(?:and|or|/|&)\W*(?:yes|no)\b")


def parse_yes_no(text: str | None) -> bool | None:
    """True for yes, False for no, None when ``text`` gives no clear verdict (module rules)."""
    if not text:
        return None
    clean = _normalise(text)
    value = _json_value(clean, _YES_NO_KEYS)
    if isinstance(value, bool):
        return value
    if isinstance(value, str):
        return parse_yes_no(value)
    opening = re.sub(r"^[\W_]+", "", clean)
    for pattern, verdict in _OPENING:
        match = pattern.match(opening)
        if match:
            return None if _BOTH_WAYS.match(opening, match.end()) else verdict
    verdicts = list(_VERDICT.finditer(clean))
    if not verdicts:
        return None
    last = verdicts[-1]
    if _BOTH_WAYS.match(clean, last.end()):
        return None
    return last.group(1) == "yes"
