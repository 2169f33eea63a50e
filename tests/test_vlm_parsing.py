"""Reading decisions out of awkward VLM answers: clear ones are read, ambiguous ones are None."""

from __future__ import annotations

import pytest

from effinav.vlm.parsing import parse_choice, parse_yes_no

LONG_REASONING = (
    "Let me look at each area in turn. Area 1 shows a kitchen counter with a fridge, which is "
    "not where a bed would be. Area 2 is a corridor that seems to continue, but it is narrow and "
    "I can see a bathroom door at its end. Area 4 is a window. Area 3 shows an open door with a "
    "glimpse of a carpet and a lamp, which is typical of a bedroom. " * 3
    + "Therefore, the best area to reach is area 3."
)

CHOICES = [
    # (answer, num_options, expected)
    ("3", 4, 3),
    ("Area 3.", 4, 3),
    (" 2 ", 4, 2),
    ("2\n", 4, 2),
    ("Area 3 (the open door on the left)", 4, 3),
    ("I'd go with the third one", 4, 3),
    ("I'd go with the third one.", 4, 3),
    ("The second area looks best.", 4, 2),
    ("Option #2", 4, 2),
    ("#4", 4, 4),
    ("the 2nd", 4, 2),
    ("The 3rd area.", 4, 3),
    ("two", 4, 2),
    ("Two.", 4, 2),
    ("Area two", 4, 2),
    ("I pick three", 4, 3),
    ("**2**", 4, 2),
    ("The answer is **3**.", 4, 3),
    ("`1`", 4, 1),
    ("Answer: 3", 4, 3),
    ("Final answer: 1", 4, 1),
    ("٣", 4, 3),
    ("المنطقة ٢", 4, 2),
    ("３", 4, 3),
    ("3️⃣", 4, 3),
    ("Area 2 🛏️", 4, 2),
    ('{"answer": 3}', 4, 3),
    ('{"choice": "2"}', 4, 2),
    ('{"Area": "area 1", "reason": "door"}', 4, 1),
    ('```json\n{"answer": 4}\n```', 4, 4),
    ('{"answer": 9}', 4, None),
    ('{"answer": "none"}', 4, None),
    ("The best area is 2, since area 1 is a wall.", 4, 2),
    ("Area 2 is the best option.", 4, 2),
    ("Area 2 looks best, but area 3 has a door.", 4, 2),
    ("I choose area 3 because areas 1 and 2 are already explored.", 4, 3),
    ("Of the areas 1 to 4, I choose 3.", 4, 3),
    ("1. Kitchen\n2. Hallway\n3. Bedroom door\nThe best area is 3.", 3, 3),
    ("Area 1 is best for a kitchen, but to find a bed area 3 is best.", 4, 3),
    (LONG_REASONING, 4, 3),
    ("The area 3 m ahead, area 2.", 4, 2),
    ("No. 3", 4, 3),
    ("Area 3 seems to be the most promising.", 4, 3),
    ("I recommend area 2.", 4, 2),
    ("I would go for number 4", 4, 4),
    ("The best option would be the fourth area", 4, 4),
    ("Answer: Area 2\n\nReason: area 1 is a wall", 4, 2),
    ("Areas 1-3 are explored, so 4", 4, 4),
    # ambiguous or no decision
    ("3 or 4", 4, None),
    ("I'd choose 3 or 4.", 4, None),
    ("Areas 2 and 3", 4, None),
    ("2/3", 4, None),
    ("Both 2 and 3 are good", 4, None),
    ("area 1, area 2", 4, None),
    ("none", 4, None),
    ("None of them.", 4, None),
    ("Neither", 2, None),
    ("I would choose none of them; area 2 is a closet.", 4, None),
    ("No area leads to a bed.", 4, None),
    ("0", 4, None),
    ("", 4, None),
    ("   ", 4, None),
    ("I cannot tell from this image.", 4, None),
    ("I'd go with this one", 4, None),
    ("First, let me think.", 4, None),
    ("5", 4, None),
    ("Area 12", 4, None),
    ("-1", 4, None),
    ("2.5", 4, None),
    ("Qwen2.5 says hello", 4, None),
    ("🤔", 4, None),
    ("3", 0, None),
]


@pytest.mark.parametrize(("answer", "num_options", "expected"), CHOICES)
def test_parse_choice(answer, num_options, expected):
    assert parse_choice(answer, num_options) == expected


def test_parse_choice_accepts_none_text():
    assert parse_choice(None, 3) is None


YES_NO = [
    ("Yes", True),
    ("Yes.", True),
    ("yes", True),
    ("YES!", True),
    ("Yes, the green area leads to an unexplored bedroom.", True),
    ("**Yes**", True),
    ("Yeah", True),
    ("Sure", True),
    ("Definitely!", True),
    ("Absolutely.", True),
    ("Of course", True),
    ("I think so.", True),
    ("I think yes", True),
    ("Answer: yes", True),
    ("True", True),
    ("Correct.", True),
    ("The answer is: Yes", True),
    ("so yes", True),
    ("👍", True),
    ("✅ Yes", True),
    ('{"answer": "yes"}', True),
    ('{"answer": true}', True),
    ('{"good_option": true, "reason": "unexplored"}', True),
    (
        "The coloured area lies at the edge of the explored region and opens to a room not "
        "yet seen. Therefore, yes, it is a good option.",
        True,
    ),
    ("The area is unexplored.\nYes.", True),
    ("No", False),
    ("NO", False),
    ("No.", False),
    ("No, because the area was already explored.", False),
    ("Nope", False),
    ("NOPE", False),
    ("No. The area is explored, yes.", False),
    ("Not really", False),
    ("Not a good option.", False),
    ("Definitely not.", False),
    ("Probably not", False),
    ("I don't think so", False),
    ("False", False),
    ("👎", False),
    ("❌", False),
    ('{"answer": "no"}', False),
    ('{"decision": false}', False),
    ("The coloured area only revisits the kitchen, so the answer is no.", False),
    ("It has no walls in it. In conclusion: no.", False),
    # no verdict
    ("yes and no", None),
    ("Yes or no?", None),
    ("yes/no", None),
    ("Maybe", None),
    ("Not sure", None),
    ("I'm not sure.", None),
    ("It depends on the room.", None),
    ("", None),
    ("   ", None),
    ("The coloured area is in the north of the map.", None),
    ("There are no obstacles there.", None),
    ("🤔", None),
    ("Nothing to see", None),
]


@pytest.mark.parametrize(("answer", "expected"), YES_NO)
def test_parse_yes_no(answer, expected):
    assert parse_yes_no(answer) is expected


def test_parse_yes_no_accepts_none_text():
    assert parse_yes_no(None) is None
