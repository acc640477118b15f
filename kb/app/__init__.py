"""The front ends: the ``linkkb`` command (``cli`` and its ``commands``) and the HTTP service
(``service``). The only layer that may import all the others; nothing below it imports it."""
