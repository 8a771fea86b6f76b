"""The interaction loop and what runs it: understanding a request, the conversation, acting from the learned values
(``interaction``, ``dialogue``, ``acting``, ``batching``, ``users``, ``phrasing``), the public agent of verbs and
places (``agent``), BabyAI's own levels (``babyai``) and the thesis' evaluation (``evaluation``). It sits above
``core/language`` and ``core/values``; nothing below imports it."""
