"""What a method author imports: the method contract, site helpers, the registry."""
