"""The KB's reasoners at work: the model cache, fitting, answering queries, write-back, object search, active perception."""
