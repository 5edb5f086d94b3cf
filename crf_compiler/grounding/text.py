"""The grounding's words: normalising, stemming, clauses, and the vocabulary both the rules
grounder and the constraint parser read (kept here so neither imports the other)."""

from __future__ import annotations

import re

STOPWORDS = frozenset(
    "a an the of to in on at for with and or then it its this that these those is are be "
    "please now also all any some my our your their me us we you i do does from by near "
    "around over about up down keep stay".split()
)
# Words that grounding already gives a meaning; they never identify a scene object.
KEYWORDS = frozenset(
    "map mapping mapped search searching find locate survivor survivors victim victims zone "
    "area sector quadrant disaster thermal infrared heat relay link uav inspect inspection "
    "orbit circle examine check look avoid north south east west site region drone drones "
    "send two three one pair both another other immediately photograph damage life signal "
    "signals body just only nothing else high altitude provide have provide".split()
)

# A goal that only a heat sensor sees: the searcher's infrared.
RE_THERMAL = re.compile(
    r"\b(thermal|infrared|ir|flir|heat|heat signatures?|body heat|warm bodies|"
    r"life signals?|signs? of life|vital signs|anyone alive|people alive)\b"
)
# A goal the mapping camera serves (the inspector's scene camera).
RE_CAMERA = re.compile(
    r"\b(photograph\w*|photos?|pictures?|imagery|images?|video|camera|visual\w*|"
    r"assess(?:ing)? (?:the )?damage|damage assessment|structural damage)\b"
)
# Words that ask for speed: straight to a known landmark, no mapping first.
RE_URGENT = re.compile(
    r"\b(immediately|right away|right now|at once|asap|straight away|without delay|"
    r"urgent|urgently|emergency|as fast as possible|as soon as possible)\b"
)
# The relay's altitude words.
RE_HIGH_RELAY = re.compile(
    r"\b(high altitude|high up|high level|as high as (?:possible|allowed)|"
    r"maximum altitude|top altitude|up high|high relay|overhead)\b"
)
# Words that exclude everything but the named task.
RE_ONLY = re.compile(
    r"\b(just|only|nothing else|nothing more|no other tasks?|that's all|that is all)\b"
)
# A duty the operator explicitly does not want.
RE_NOT_SEARCH = re.compile(
    r"\b(no search\w*|don't search|do not search|without search\w*|no need to search|"
    r"not search\w*|no thermal|no infrared|nothing else)\b"
)
RE_RELAY_LINK = re.compile(
    r"\b(relay|comms|communications?|radio contact|in contact|link to (the )?base)\b"
)
RE_AVOID = re.compile(
    r"\b(avoid|stay out of|stay away from|keep out of|keep away from|keep clear of|"
    r"steer clear of|do not fly over|don't fly over|no fly over|never fly over)\b"
)


def normalise(text: str) -> str:
    """Lower case, hyphens and underscores as spaces, single spaces."""
    t = text.lower().replace("-", " ").replace("_", " ")
    return re.sub(r"\s+", " ", t).strip()


_NO_STEM = frozenset({"infrared", "red", "hundred", "speed", "shed", "bed", "always", "this"})


def stem(word: str) -> str:
    """A crude, deterministic stemmer: enough to match `roofed` with `roof`."""
    if word in _NO_STEM:
        return word
    for suffix in ("ing", "ed", "es", "s"):
        if len(word) > len(suffix) + 2 and word.endswith(suffix):
            root = word[: -len(suffix)]
            if suffix in ("ing", "ed") and len(root) > 2 and root[-1] == root[-2] not in "lsz":
                root = root[:-1]  # mapping -> map, planned -> plan
            return root
    return word


# Loose wording for landmark labels: the word an operator says -> the label's word.
SYNONYMS = {
    "house": "building",
    "home": "building",
    "structure": "building",
    "tank": "tower",
    "clinic": "hospital",
    "medical": "hospital",
    "destroyed": "collapsed",
    "damaged": "collapsed",
    "fallen": "collapsed",
    "ruined": "collapsed",
    "rooftop": "roof",
    "roofed": "roof",
}


def content_words(text: str) -> list[str]:
    """Stemmed words of a text that could name an object (operators' synonyms mapped)."""
    words = re.findall(r"[a-z0-9]+", normalise(text))
    return [stem(SYNONYMS.get(w, w)) for w in words if w not in STOPWORDS and w not in KEYWORDS]


def split_clauses(text: str) -> list[str]:
    """Clauses of an utterance: split at `, ; .` and at `then` / `and then`."""
    verbs = r"keep|stay|avoid|use|search|map|inspect|orbit|fly|hold|return|do|don't|never|make"
    parts = re.split(
        rf"[,;.!?]|\band then\b|\bthen\b|\bbut\b|\band (?=(?:{verbs})\b)", text, flags=re.I
    )
    return [p.strip() for p in parts if p.strip()]
